#!/usr/bin/env python3
"""Exports the compiled D4RL Franka Kitchen (d4rl==1.1, MuJoCo 3.1.4) to configs/kitchen/kitchen-model.json.

Every constant sisl's Kitchen world reads comes from this file, taken from the compiled model and from
the two files of the original env that hold the rest: body frames in their parent, masses and principal
inertias; joints (hinge, slide, free) with axes, ranges, damping, armature, friction loss, stiffness;
the joint equalities (knob → burner, switch → light); the position actuators (kp, force and control
ranges); every collidable geom with its contact settings, and the collision meshes' convex hulls; the
named sites (handles, end effector); the option block. From the env's Python and config files: the
reset pose `init_qpos` (kitchen_multitask_v0.py), the per-entry observation-noise amplitudes and the
servo-target bounds (franka_config.xml, times the env's robot_noise_ratio 0.1), the frame skip; each
subtask's observation entries, completed values and the completion distance (kitchen_envs.py).

    scripts/python-env.sh mujoco==3.1.4 >/dev/null && .venv/bin/python scripts/export_kitchen_model.py [--check]

`--check` compares the committed JSON with a fresh export and exits 1 on any difference.
"""
import ast
import re
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import mujoco

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mujoco_export  # noqa: E402
from mujoco_export import ROOT, compact_json, d4rl_wheel, floats  # noqa: E402

OUT = ROOT / "configs" / "kitchen" / "kitchen-model.json"
KITCHEN = "d4rl/kitchen/"
MODEL = KITCHEN + "adept_envs/franka/assets/franka_kitchen_jntpos_act_ab.xml"
ENV = KITCHEN + "adept_envs/franka/kitchen_multitask_v0.py"
ROBOT_CONFIG = KITCHEN + "adept_envs/franka/robot/franka_config.xml"
SUBTASKS = KITCHEN + "kitchen_envs.py"
# kitchen_multitask_v0.py: KitchenV0(frame_skip=40), robot_noise_ratio = 0.1, N_DOF_ROBOT 9, N_DOF_OBJECT 21.
FRAME_SKIP, NOISE_RATIO, N_ROBOT, N_OBJECT = 40, 0.1, 9, 21

GEOM_TYPES = {mujoco.mjtGeom.mjGEOM_PLANE: "plane", mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
              mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule", mujoco.mjtGeom.mjGEOM_ELLIPSOID: "ellipsoid",
              mujoco.mjtGeom.mjGEOM_CYLINDER: "cylinder", mujoco.mjtGeom.mjGEOM_BOX: "box",
              mujoco.mjtGeom.mjGEOM_MESH: "mesh"}
JOINT_TYPES = {mujoco.mjtJoint.mjJNT_FREE: "free", mujoco.mjtJoint.mjJNT_HINGE: "hinge",
               mujoco.mjtJoint.mjJNT_SLIDE: "slide"}


def extract(tmp):
    """The kitchen's files out of the d4rl wheel into `tmp` (the model includes its siblings by path)."""
    with zipfile.ZipFile(d4rl_wheel()) as z:
        for member in z.namelist():
            if member.startswith(KITCHEN):
                z.extract(member, tmp)
    return Path(tmp)


def init_qpos(env_source):
    """The literal `self.init_qpos = np.array([...])` of KitchenV0 (the one after the keyframe's)."""
    found = re.findall(r"self\.init_qpos = np\.array\((\[[^\]]*\])\)", env_source)
    if len(found) != 1:
        sys.exit(f"export_kitchen_model.py: expected one init_qpos literal in {ENV}, found {len(found)}")
    return [float(x) for x in ast.literal_eval(found[0])]


def subtasks(source):
    """`OBS_ELEMENT_INDICES`, `OBS_ELEMENT_GOALS` and `BONUS_THRESH` of kitchen_envs.py: each subtask's
    observation entries and their completed values, and the completion distance."""
    tree = ast.parse(source)
    found = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            name = node.targets[0].id
            if name in ("OBS_ELEMENT_INDICES", "OBS_ELEMENT_GOALS", "BONUS_THRESH"):
                # The dict values are np.array([...]) calls: read their list literals.
                text = ast.get_source_segment(source, node.value).replace("np.array(", "(")
                found[name] = ast.literal_eval(text)
    if set(found) != {"OBS_ELEMENT_INDICES", "OBS_ELEMENT_GOALS", "BONUS_THRESH"}:
        sys.exit(f"export_kitchen_model.py: {SUBTASKS} lacks {sorted(set(['OBS_ELEMENT_INDICES', 'OBS_ELEMENT_GOALS', 'BONUS_THRESH']) - set(found))}")
    table = [{"name": k, "indices": [int(i) for i in v], "goal": [float(g) for g in found["OBS_ELEMENT_GOALS"][k]]}
             for k, v in found["OBS_ELEMENT_INDICES"].items()]
    return table, float(found["BONUS_THRESH"])


def robot_config(xml_text):
    """Per observation entry (the first 30 qpos): pos_noise_amp · robot_noise_ratio, and pos_bound."""
    root = ET.fromstring(xml_text)
    amps, bounds = [], []
    for i in range(N_ROBOT + N_OBJECT):
        node = root.find(f"qpos{i}")
        amps.append(NOISE_RATIO * float(node.get("pos_noise_amp")))
        bounds.append([float(x) for x in node.get("pos_bound").split()])
    return amps, bounds[:N_ROBOT]


def mesh_hull(m, mesh):
    """The vertices of MuJoCo's convex hull of `mesh` (what its collisions use), in the mesh's frame."""
    adr = int(m.mesh_graphadr[mesh])
    start, count = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
    verts = m.mesh_vert[start:start + count]
    if adr < 0:
        return [floats(v) for v in verts]
    # mesh_graph: numvert, numface, vert_edgeadr[numvert], vert_globalid[numvert], edges, faces.
    numvert = int(m.mesh_graph[adr])
    ids = m.mesh_graph[adr + 2 + numvert:adr + 2 + 2 * numvert]
    return [floats(verts[int(i)]) for i in ids]


def export(m, env_source, config_xml, subtasks_source):
    name = lambda kind, i: mujoco.mj_id2name(m, kind, i) or ""
    O = mujoco.mjtObj
    bodies = [{
        "name": name(O.mjOBJ_BODY, b), "parent": int(m.body_parentid[b]) - 1,  # -1 = the world
        "pos": floats(m.body_pos[b]), "quat": floats(m.body_quat[b]),
        "mass": float(m.body_mass[b]), "ipos": floats(m.body_ipos[b]), "iquat": floats(m.body_iquat[b]),
        "inertia": floats(m.body_inertia[b]), "mocap": bool(m.body_mocapid[b] >= 0),
    } for b in range(1, m.nbody)]
    joints = []
    for j in range(m.njnt):
        d, q = int(m.jnt_dofadr[j]), int(m.jnt_qposadr[j])
        joints.append({
            "name": name(O.mjOBJ_JOINT, j) or f"{name(O.mjOBJ_BODY, int(m.jnt_bodyid[j]))}_free",
            "body": int(m.jnt_bodyid[j]) - 1, "type": JOINT_TYPES[m.jnt_type[j]], "qpos_adr": q, "dof_adr": d,
            "pos": floats(m.jnt_pos[j]), "axis": floats(m.jnt_axis[j]),
            "limited": bool(m.jnt_limited[j]), "range": floats(m.jnt_range[j]),
            "damping": float(m.dof_damping[d]), "armature": float(m.dof_armature[d]),
            "frictionloss": float(m.dof_frictionloss[d]),
            "stiffness": float(m.jnt_stiffness[j]), "springref": float(m.qpos_spring[q]),
            "solref": floats(m.jnt_solref[j]), "solimp": floats(m.jnt_solimp[j]), "margin": float(m.jnt_margin[j]),
        })
    couplings = []
    for e in range(m.neq):
        if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT or not m.eq_active0[e]:
            continue
        # MuJoCo: q1 - ref1 = Σ_k c_k (q2 - ref2)^k; here every ref is 0 and only c_1 is non-zero.
        couplings.append({"joint": int(m.eq_obj1id[e]), "follows": int(m.eq_obj2id[e]), "polycoef": floats(m.eq_data[e][:5]),
                          "solref": floats(m.eq_solref[e]), "solimp": floats(m.eq_solimp[e])})
    actuators = [{
        "name": name(O.mjOBJ_ACTUATOR, a), "joint": int(m.actuator_trnid[a, 0]),
        "kp": float(m.actuator_gainprm[a, 0]), "bias": floats(m.actuator_biasprm[a, :3]),
        "forcerange": floats(m.actuator_forcerange[a]), "ctrlrange": floats(m.actuator_ctrlrange[a]),
    } for a in range(m.nu)]
    geoms, meshes = [], {}
    for g in range(m.ngeom):
        if not (m.geom_contype[g] or m.geom_conaffinity[g]):
            continue  # visual only
        kind = GEOM_TYPES[m.geom_type[g]]
        geom = {
            "name": name(O.mjOBJ_GEOM, g), "body": int(m.geom_bodyid[g]) - 1, "type": kind,
            "size": floats(m.geom_size[g]), "pos": floats(m.geom_pos[g]), "quat": floats(m.geom_quat[g]),
            "contype": int(m.geom_contype[g]), "conaffinity": int(m.geom_conaffinity[g]), "condim": int(m.geom_condim[g]),
            "friction": floats(m.geom_friction[g]), "margin": float(m.geom_margin[g]),
            "solref": floats(m.geom_solref[g]), "solimp": floats(m.geom_solimp[g]),
        }
        if kind == "mesh":
            mesh = int(m.geom_dataid[g])
            geom["mesh"] = name(O.mjOBJ_MESH, mesh)
            meshes[geom["mesh"]] = mesh_hull(m, mesh)
        geoms.append(geom)
    sites = [{"name": name(O.mjOBJ_SITE, s), "body": int(m.site_bodyid[s]) - 1,
              "pos": floats(m.site_pos[s]), "quat": floats(m.site_quat[s])} for s in range(m.nsite)]
    amps, bounds = robot_config(config_xml)
    table, threshold = subtasks(subtasks_source)
    qpos = init_qpos(env_source)
    if len(qpos) != m.nq:
        sys.exit(f"export_kitchen_model.py: init_qpos has {len(qpos)} entries, the model {m.nq}")
    return {
        "source": f"d4rl==1.1 {MODEL} compiled by mujoco {mujoco.__version__}, with {ENV} and {ROBOT_CONFIG}; "
                  "written by scripts/export_kitchen_model.py",
        "timestep": float(m.opt.timestep), "frame_skip": FRAME_SKIP,
        "integrator": {0: "Euler", 1: "RK4", 2: "implicit", 3: "implicitfast"}[int(m.opt.integrator)],
        "solver_iterations": int(m.opt.iterations), "gravity": floats(m.opt.gravity),
        "nq": int(m.nq), "nv": int(m.nv), "robot_dofs": N_ROBOT, "object_dofs": N_OBJECT,
        "init_qpos": qpos, "obs_noise_amplitude": amps, "servo_target_bounds": bounds,
        "subtasks": table, "completion_threshold": threshold,
        "bodies": bodies, "joints": joints, "couplings": couplings, "actuators": actuators,
        "geoms": geoms, "meshes": meshes, "sites": sites,
    }


def exported_text():
    with tempfile.TemporaryDirectory() as tmp:
        base = extract(tmp)
        model = mujoco.MjModel.from_xml_path(str(base / MODEL))
        texts = [(base / f).read_text() for f in (ENV, ROBOT_CONFIG, SUBTASKS)]
        return compact_json(export(model, *texts))


if __name__ == "__main__":
    mujoco_export.main(__doc__, "export_kitchen_model.py", OUT, exported_text)
