use std::path::{Path, PathBuf};

use super::*;

fn model_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/kitchen/kitchen-model.json")
}

#[test]
fn the_model_is_the_compiled_d4rl_kitchen() {
    let m = KitchenModel::load(&model_path()).unwrap();
    assert_eq!((m.nq, m.nv, m.timestep, m.frame_skip, m.integrator.as_str()), (30, 29, 0.002, 40, "Euler"));
    // The arm: seven hinges on a chain of links from the base, then the two finger slides.
    let arm: Vec<&str> = m.joints[..9].iter().map(|j| j.name.as_str()).collect();
    assert_eq!(arm[0], "panda0_joint1");
    assert_eq!(arm[8], "panda0_finger_joint2");
    assert!(m.joints[..7].iter().all(|j| j.kind == "hinge" && j.axis == [0.0, 0.0, 1.0]));
    assert!(m.joints[7..9].iter().all(|j| j.kind == "slide" && j.armature == 5.0 && j.range == [0.0, 0.04]));
    for w in m.joints[..8].windows(2) {
        assert_eq!(m.bodies[w[1].body as usize].parent, w[0].body, "{} hangs from {}", w[1].name, w[0].name);
    }
    // The position servos of the original (kp, force limits) in the action's order.
    let kp: Vec<f64> = m.actuators.iter().map(|a| a.kp).collect();
    assert_eq!(kp, [870.0, 870.0, 870.0, 870.0, 120.0, 120.0, 120.0, 500.0, 500.0]);
    assert_eq!((m.actuators[0].forcerange, m.actuators[6].forcerange), ([-87.0, 87.0], [-12.0, 12.0]));
    // knob_i = 174 · burner_i, lightswitch = 14 · light.
    let coupled: Vec<(&str, &str, f64)> =
        m.couplings.iter().map(|c| (m.joints[c.joint].name.as_str(), m.joints[c.follows].name.as_str(), c.polycoef[1])).collect();
    assert_eq!(coupled[1], ("knob_Joint_2", "burner_Joint_2", 174.0));
    assert_eq!(coupled[4], ("lightswitch_joint", "light_joint", 14.0));
    // The doors' friction loss and the burners' springs; the kettle's free joint last (qpos 23–29).
    assert_eq!(m.joint("microjoint").unwrap().1.frictionloss, 2.0);
    assert_eq!(m.joint("burner_Joint_2").unwrap().1.stiffness, 1.0);
    assert_eq!(m.joints.last().map(|j| (j.kind.as_str(), j.qpos_adr)), Some(("free", 23)));
    // The reset pose starts joint 2 on its limit; the noise is 0.01 on the robot, 0.0005 on the kettle's z.
    assert!((m.init_qpos[1] - -1.76848573).abs() < 1e-9 && (m.init_qpos[25] - 1.61944683).abs() < 1e-9);
    assert!((m.obs_noise_amplitude[0] - 0.01).abs() < 1e-12 && (m.obs_noise_amplitude[25] - 0.0005).abs() < 1e-12);
    assert_eq!(m.servo_target_bounds[5], [0.0, 3.8]);
    // Collision: the arm's convex meshes, the fingers' capsules; the handle sites.
    assert_eq!(m.meshes.len(), 9);
    assert!(m.geoms.iter().any(|g| g.mesh.as_deref() == Some("hand_col")));
    for site in ["end_effector", "knob2_site", "knob4_site", "light_site", "slide_site", "hinge_site2", "microhandle_site", "kettle_site"] {
        assert!(m.site(site).is_some(), "{site}");
    }
}

#[test]
fn a_malformed_model_is_one_line_naming_the_file_and_the_fault() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(model_path()).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["init_qpos"].as_array_mut().unwrap().pop();
    let path = dir.path().join("kitchen.json");
    std::fs::write(&path, value.to_string()).unwrap();
    let err = KitchenModel::load(&path).unwrap_err().to_string();
    assert!(err.contains("kitchen.json") && err.contains("init_qpos has 29 entries, not 30") && !err.contains('\n'), "{err}");
    value["actuators"][3]["joint"] = 4.into();
    std::fs::write(&path, value.to_string()).unwrap();
    assert!(KitchenModel::load(&path).is_err());
}
