//! Executing skills in a world: a new z every H_s steps (from the prior, or from q on a dataset window), actions from π_l's mean.

use burn::tensor::{Device, Tensor, TensorData};
use sisl_envs::Env;
use sisl_nets::SkillModel;

fn row(values: &[f32], device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values.to_vec(), [1, values.len()]), device)
}

fn to_vec(t: Tensor<2>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().expect("f32 tensors")
}

/// Runs `skills` skills from the env's current state, each z drawn from p(z | s) at its first
/// step; returns the observations visited (the first included). Stops early if the episode ends.
pub fn prior_rollout(model: &SkillModel, env: &mut dyn Env, skills: usize, device: &Device) -> Vec<Vec<f32>> {
    let horizon = model.config().horizon;
    let mut path = vec![env.observation().to_vec()];
    for _ in 0..skills {
        let z = model.prior(row(env.observation(), device)).rsample();
        for _ in 0..horizon {
            let a = to_vec(model.decode(row(env.observation(), device), z.clone()));
            let step = env.step(&a);
            path.push(env.observation().to_vec());
            if step.done() {
                return path;
            }
        }
    }
    path
}

/// Replays one dataset window: z = q's mean on the window's states and actions, then π_l closed
/// loop from the env's current state (which the caller sets to the window's first state) for the
/// window's length, or until the episode ends. Returns the observations visited, the first included.
pub fn reconstruct_window(model: &SkillModel, env: &mut dyn Env, states: &[f32], actions: &[f32], device: &Device) -> Vec<Vec<f32>> {
    let cfg = model.config();
    let h = cfg.horizon;
    let s = Tensor::<3>::from_data(TensorData::new(states.to_vec(), [1, h, cfg.state_dim]), device);
    let a = Tensor::<3>::from_data(TensorData::new(actions.to_vec(), [1, h, cfg.action_dim]), device);
    let z = model.encode(s, a).mean;
    let mut path = vec![env.observation().to_vec()];
    for _ in 0..h {
        let act = to_vec(model.decode(row(env.observation(), device), z.clone()));
        let step = env.step(&act);
        path.push(env.observation().to_vec());
        if step.done() {
            break;
        }
    }
    path
}

/// Replays a whole trajectory skill by skill: for each of its whole H_s-step windows, z = q's mean
/// on the window, then π_l closed loop for H_s steps from wherever the previous skill left the env
/// (which the caller sets to the trajectory's first state), until the episode ends. Returns the
/// observations visited.
pub fn replay_trajectory(model: &SkillModel, env: &mut dyn Env, states: &[f32], actions: &[f32], device: &Device) -> Vec<Vec<f32>> {
    let cfg = model.config();
    let (h, sd, ad) = (cfg.horizon, cfg.state_dim, cfg.action_dim);
    let windows = (states.len() / sd).min(actions.len() / ad) / h;
    let mut path = vec![env.observation().to_vec()];
    for k in 0..windows {
        let s = &states[k * h * sd..(k + 1) * h * sd];
        let a = &actions[k * h * ad..(k + 1) * h * ad];
        let part = reconstruct_window(model, env, s, a, device);
        let ended = part.len() <= h;
        path.extend(part.into_iter().skip(1));
        if ended {
            break;
        }
    }
    path
}
