//! The LSTM cell as one fused burn op on the flex device (a backend extension with its own backward), the composed tensor ops elsewhere.
//!
//! Composed from burn ops, one cell step is ~34 tensor ops forward (four gate slices, each
//! nonlinearity three or four ops on `exp`) and about as many backward, each allocating its
//! output and an autodiff node; the gate slices' backward also zero-fills the whole gate tensor
//! four times. Fused, a step is one pass forward ([`lstm_kernels::forward`]) and one backward.
//! The op maps gates `[batch, 4n]` and the previous state `[h c]` (`[batch, 2n]`) to the new `[h c]`.

use crate::lstm_kernels;
use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::{Autodiff, Backend, DispatchDevice, Flex, backend_extension, tensor::FloatTensor};
use burn::tensor::{DType, Shape, Tensor, TensorData};
use burn_flex::FlexTensor;

/// The fused cell, implemented for the flex device with and without autodiff.
#[backend_extension(Flex, Autodiff)]
pub trait LstmCellBackend: Backend {
    /// `[h c]` of one step from the gates (pre-activations, order i f g o) and the previous `[h c]`.
    fn lstm_cell(gates: FloatTensor<Self>, prev: FloatTensor<Self>) -> FloatTensor<Self>;
}

/// Whether the fused op serves tensors on this device with this element type.
pub fn fused_cell_available(device: &burn::tensor::Device, dtype: DType) -> bool {
    dtype == DType::F32 && matches!(device.as_dispatch().clone().inner(), DispatchDevice::Flex(_))
}

/// The fused step on tensors (flex device, f32: see [`fused_cell_available`]).
pub fn lstm_cell(gates: Tensor<2>, prev: Tensor<2>) -> Tensor<2> {
    Tensor::from_dispatch(<burn::backend::Dispatch as LstmCellBackend>::lstm_cell(gates.into_dispatch(), prev.into_dispatch()))
}

/// An f32 view of a flex tensor, copied to a dense layout where it is strided.
fn dense(t: &FlexTensor) -> std::borrow::Cow<'_, [f32]> {
    match t.as_slice::<f32>() {
        Some(s) => std::borrow::Cow::Borrowed(s),
        None => std::borrow::Cow::Owned(t.to_contiguous().as_slice::<f32>().expect("a contiguous f32 tensor").to_vec()),
    }
}

fn flex(values: Vec<f32>, rows: usize, cols: usize) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, Shape::new([rows, cols])))
}

/// Rows and hidden units of a gates tensor, checked against the previous state's shape.
fn cell_dims(gates: &FlexTensor, prev: &FlexTensor) -> (usize, usize) {
    let (g, p) = (gates.layout().shape(), prev.layout().shape());
    assert!(
        g.num_dims() == 2 && p.num_dims() == 2 && g[0] == p[0] && g[1] % 4 == 0 && p[1] * 2 == g[1],
        "LSTM cell: gates {g:?} and state {p:?} do not fit [batch, 4n] and [batch, 2n]"
    );
    (g[0], g[1] / 4)
}

/// The forward pass; with `keep`, also the activations the backward pass needs.
fn forward(gates: &FlexTensor, prev: &FlexTensor, keep: bool) -> (FlexTensor, Option<FlexTensor>) {
    let (rows, n) = cell_dims(gates, prev);
    let mut out = vec![0.0f32; rows * 2 * n];
    let mut act = keep.then(|| vec![0.0f32; rows * 5 * n]);
    lstm_kernels::forward(n, &dense(gates), &dense(prev), &mut out, act.as_deref_mut());
    (flex(out, rows, 2 * n), act.map(|a| flex(a, rows, 5 * n)))
}

impl LstmCellBackend for Flex {
    fn lstm_cell(gates: FlexTensor, prev: FlexTensor) -> FlexTensor {
        forward(&gates, &prev, false).0
    }
}

/// What the backward pass keeps: the activations `[σ(i) σ(f) tanh(g) σ(o) tanh(c)]` and the previous state.
#[derive(Debug)]
struct CellBackward;

impl Backward<Flex, 2> for CellBackward {
    type State = (FlexTensor, FlexTensor);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [gates_node, prev_node] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        let (act, prev) = ops.state;
        let (rows, n) = (prev.layout().shape()[0], prev.layout().shape()[1] / 2);
        let mut d_gates = vec![0.0f32; rows * 4 * n];
        let mut d_prev = prev_node.as_ref().map(|_| vec![0.0f32; rows * 2 * n]);
        lstm_kernels::backward(n, &dense(&grad), &dense(&act), &dense(&prev), &mut d_gates, d_prev.as_deref_mut());
        if let Some(node) = gates_node {
            grads.register::<Flex>(node.id, flex(d_gates, rows, 4 * n));
        }
        if let (Some(node), Some(d)) = (prev_node, d_prev) {
            grads.register::<Flex>(node.id, flex(d, rows, 2 * n));
        }
    }
}

impl<C: CheckpointStrategy> LstmCellBackend for Autodiff<Flex, C> {
    fn lstm_cell(gates: FloatTensor<Self>, prev: FloatTensor<Self>) -> FloatTensor<Self> {
        match CellBackward.prepare::<C>([gates.node(), prev.node()]).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let (out, act) = forward(gates.primitive(), prev.primitive(), true);
                prep.finish((act.expect("kept activations"), prev.into_primitive()), out)
            }
            OpsKind::UnTracked(prep) => prep.finish(forward(gates.primitive(), prev.primitive(), false).0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;

    fn values(t: Tensor<2>) -> Vec<f32> {
        t.into_data().try_to_vec().unwrap()
    }

    /// The composed reference: the same equations from burn's own ops.
    fn composed(gates: Tensor<2>, prev: Tensor<2>, n: usize) -> Tensor<2> {
        let s = |x: Tensor<2>| burn::tensor::activation::sigmoid(x);
        let i = s(gates.clone().narrow(1, 0, n));
        let f = s(gates.clone().narrow(1, n, n));
        let g = gates.clone().narrow(1, 2 * n, n).tanh();
        let o = s(gates.narrow(1, 3 * n, n));
        let c = f * prev.narrow(1, n, n) + i * g;
        Tensor::cat(vec![o * c.clone().tanh(), c], 1)
    }

    #[test]
    fn the_fused_cell_and_its_gradients_match_burns_composed_ops() {
        let (rows, n) = (5, 4);
        let device = Device::flex().autodiff();
        let g: Vec<f32> = (0..rows * 4 * n).map(|k| ((k * 29 % 23) as f32 - 11.0) / 4.0).collect();
        let p: Vec<f32> = (0..rows * 2 * n).map(|k| ((k * 13 % 11) as f32 - 5.0) / 4.0).collect();
        let w: Vec<f32> = (0..rows * 2 * n).map(|k| ((k * 7 % 5) as f32 - 2.0) / 2.0).collect();
        let run = |fused: bool| {
            let gates = Tensor::<2>::from_data(TensorData::new(g.clone(), [rows, 4 * n]), &device).require_grad();
            let prev = Tensor::<2>::from_data(TensorData::new(p.clone(), [rows, 2 * n]), &device).require_grad();
            let weights = Tensor::<2>::from_data(TensorData::new(w.clone(), [rows, 2 * n]), &device);
            let out = if fused { lstm_cell(gates.clone(), prev.clone()) } else { composed(gates.clone(), prev.clone(), n) };
            let grads = (out.clone() * weights).sum().backward();
            (values(out), values(gates.grad(&grads).unwrap()), values(prev.grad(&grads).unwrap()))
        };
        let (fused, reference) = (run(true), run(false));
        for (name, a, b) in
            [("output", &fused.0, &reference.0), ("gates' gradient", &fused.1, &reference.1), ("state's gradient", &fused.2, &reference.2)]
        {
            assert_eq!(a.len(), b.len());
            for (k, (x, y)) in a.iter().zip(b).enumerate() {
                assert!((x - y).abs() < 1e-5, "{name} [{k}]: fused {x} vs composed {y}");
            }
        }
        assert!(fused.1.iter().any(|&d| d.abs() > 1e-3), "the gates get a gradient");
    }

    #[test]
    fn an_untracked_cell_equals_the_tracked_one_and_inference_devices_work() {
        let (rows, n) = (3, 2);
        let g: Vec<f32> = (0..rows * 4 * n).map(|k| k as f32 / 7.0 - 1.5).collect();
        let p: Vec<f32> = (0..rows * 2 * n).map(|k| 0.5 - k as f32 / 9.0).collect();
        let on = |device: Device| {
            let gates = Tensor::<2>::from_data(TensorData::new(g.clone(), [rows, 4 * n]), &device);
            let prev = Tensor::<2>::from_data(TensorData::new(p.clone(), [rows, 2 * n]), &device);
            values(lstm_cell(gates, prev))
        };
        let plain = on(Device::flex());
        assert_eq!(plain, on(Device::flex().autodiff()));
        assert!(fused_cell_available(&Device::flex(), DType::F32) && fused_cell_available(&Device::flex().autodiff(), DType::F32));
        #[allow(deprecated)]
        let ndarray = Device::ndarray();
        assert!(!fused_cell_available(&ndarray, DType::F32) && !fused_cell_available(&Device::flex(), DType::F64));
    }

    #[test]
    fn a_strided_state_is_read_as_its_values() {
        let (rows, n) = (2, 3);
        let device = Device::flex();
        let g: Vec<f32> = (0..rows * 4 * n).map(|k| k as f32 / 10.0 - 1.0).collect();
        let gates = Tensor::<2>::from_data(TensorData::new(g, [rows, 4 * n]), &device);
        let wide = Tensor::<2>::from_data(
            TensorData::new((0..rows * 4 * n).map(|k| k as f32 / 20.0).collect::<Vec<f32>>(), [rows, 4 * n]),
            &device,
        );
        let strided = wide.narrow(1, n, 2 * n);
        let copied = Tensor::<2>::from_data(strided.clone().into_data(), &device);
        assert_eq!(values(lstm_cell(gates.clone(), strided)), values(lstm_cell(gates, copied)));
    }
}
