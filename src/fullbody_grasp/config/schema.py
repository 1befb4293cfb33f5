"""Typed configuration: one dataclass per concern.

Every value has its default in ``configs/base.yaml`` (with the paper equation/table it comes
from); the dataclass defaults below only fix the *type*. Fields marked ``scale()`` are the only
ones a scale profile (``configs/profiles/*.yaml``) may change; ablation variants
(``configs/ablations/*.yaml``) may change only the ``variant`` section.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional


def scale(default: Any, help: str = "") -> Any:
    """A field a scale profile may override (sizes, counts, iterations, devices)."""
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: type(default)(default), metadata={"scale": True, "help": help})
    return field(default=default, metadata={"scale": True, "help": help})


def const(default: Any, help: str = "") -> Any:
    """A constant of the method: fixed across profiles."""
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: type(default)(default), metadata={"scale": False, "help": help})
    return field(default=default, metadata={"scale": False, "help": help})


@dataclass
class RunConfig:
    seed: int = const(0, "global seed; same seed + same CPU run = same numbers")
    device: str = scale("cpu", "'cpu', 'cuda' or 'cuda:N'; stages check that it exists")


@dataclass
class SyntheticDataConfig:
    n_subjects: int = scale(3, "synthetic subjects s1..sN; the last one plays GRAB's s10 (IMoS test subject)")
    sequences_per_object: int = scale(1, "sequences per (subject, object) pair")
    train_objects: list = const(["cylinder", "cube", "torusknot", "wineglass", "flashlight", "stapler"],
                                "procedural stand-ins for GRAB training objects")
    test_objects: list = const(["apple", "binoculars", "camera", "mug", "toothpaste"],
                               "GOAL test objects (procedural stand-ins)")
    max_objects_per_subject: int = scale(0, "0 = every object for every subject; else a seeded subset")
    seq_seconds: float = const(6.0, "length of a generated sequence")
    workers: int = scale(1, "processes generating sequences (files do not depend on it)")
    grasp_check_attempts: int = const(5, "candidates per planned sequence checked in the simulator before it is dropped (0: no check)")
    intents: list = const(["lift", "pass", "offhand", "use"], "GRAB motion intents drawn per sequence")
    betas_std: float = const(0.3, "synthetic subject betas ~ N(0, std)")
    object_pitch_m: float = const(0.002, "SDF grid pitch for the procedural object meshes")
    object_max_faces: int = const(3000, "decimation target for the object meshes")
    table_size: list = const([0.6, 1.0, 0.05], "table box x, y, thickness (m)")
    object_yaw_range: float = const(0.6, "object yaw on the table ~ U(-r, r) rad")
    object_lateral_range: list = const([-0.25, 0.05], "object y on the table (m)")
    object_inset_range: list = const([0.10, 0.18], "object distance from the near table edge (m)")
    stand_distance_range: list = const([0.22, 0.30], "final pelvis distance from the table edge (m)")
    stand_lateral_range: list = const([0.12, 0.22], "final pelvis y minus object y (object on the right)")
    heading_range: float = const(0.2, "final heading ~ U(-r, r) rad (0 = facing the table)")
    walk_distance_range: list = const([1.0, 2.0], "walk start 1-2 m from the final standing point")
    approach_angle_range: float = const(0.6, "start direction spread around straight behind (rad)")
    walk_speed: float = const(0.9, "mean walking speed (m/s)")
    turn_seconds: float = const(0.5, "heading blends into the final heading over the last t s")
    hip_amplitude: float = const(0.35, "hip flexion amplitude (rad)")
    foot_lift_m: float = const(0.05, "swing foot lift at mid-swing (m)")
    arm_swing: float = const(0.25, "shoulder swing amplitude (rad)")
    arm_down_angle: float = const(1.3, "shoulder adduction from the T-pose to arms down (rad)")
    elbow_rest: float = const(0.25, "elbow flexion while walking (rad)")
    bob_amplitude: float = const(0.02, "walking hip height below the straight leg at the longest step (m): knees never lock")
    pelvis_drop: float = const(0.0, "pelvis below its T-pose height while walking (m)")
    reach_seconds: float = const(1.0, "walk end to grasp")
    close_seconds: float = const(0.4, "finger closure duration")
    lift_seconds: float = const(0.8, "closure end to lifted")
    lift_height_range: list = const([0.10, 0.25], "lift height (m)")
    move_key_seconds: float = const(0.35, "IK keyframe spacing of the move phase")
    move_offsets: list = const([[0.0, 0.0, 0.05], [0.25, 0.1, 0.05], [-0.05, 0.25, 0.1], [-0.15, 0.1, 0.3]],
                               "wrist displacement after the lift, one per entry of intents, person frame "
                               "(x fwd, y left, z up)")
    move_jitter_m: float = const(0.05, "uniform jitter on the move displacement (m)")
    move_twist_range: float = const(0.5, "wrist twist about the finger axis during the move (rad)")
    top_grasp_below_m: float = const(0.065, "objects lower than this get a top grasp, others a side grasp")
    side_grasp_azimuth: float = const(0.35, "side grasp palm turned from sideways towards forward (rad)")
    grasp_height_fraction: float = const(0.1, "side grasp height above the object centre, x half height")
    palm_gap_m: float = const(0.0, "palm surface to object surface at the grasp (m)")
    pregrasp_offset_m: float = const(0.08, "pre-grasp wrist back along the approach (m)")
    pregrasp_lift_m: float = const(0.05, "pre-grasp wrist raised (m)")
    finger_flex: list = const([1.0, 1.2, 0.9], "max flexion of finger segments 1-3 (rad)")
    thumb_flex: list = const([0.5, 0.6, 0.6], "max flexion of thumb segments 1-3 (rad)")
    closure_steps: int = const(24, "finger closure search steps (SMPL-X forward passes)")
    closure_bisections: int = const(4, "bisection refinements of the closure")
    touch_m: float = const(-0.0005, "a finger stops when a vertex is this close to the surface (m; < 0: that deep inside)")
    contact_m: float = const(0.005, "contact label distance (5 mm, GRAB/supp. Metric details)")
    ik_iterations: int = const(150, "Adam steps of the arm IK")
    ik_lr: float = const(0.05, "Adam step of the arm IK")
    ik_pos_scale: float = const(0.002, "IK position tolerance scale (m)")
    ik_rot_scale: float = const(0.05, "IK rotation tolerance scale (Frobenius)")
    ik_mobility: list = const([[0.15, 0.02, 0.02]] * 3 + [[0.1, 0.1, 0.1], [1.0, 1.0, 1.0], [0.2, 1.0, 0.2],
                                                         [1.0, 1.0, 1.0]],
                              "IK mobility per joint and rest axis (x, y, z): spine1-3 (flexion about x), "
                              "right collar, shoulder, elbow (flexion about y), wrist")


@dataclass
class DataConfig:
    source: str = scale("auto", "'auto' (GRAB if grab_root is set, else synthetic), 'grab' or 'synthetic'")
    grab_root: Optional[str] = scale(None, "folder holding GRAB's grab/, tools/ (see README)")
    smplx_model_dir: Optional[str] = scale(None, "folder with smplx/SMPLX_NEUTRAL.npz (or the file itself)")
    framerate: int = const(120, "GRAB capture rate (Hz)")
    goal_test_objects: list = const(["mug", "camera", "binoculars", "apple", "toothpaste"],
                                    "GOAL object test split (GOAL, Taheri et al. 2022)")
    imos_test_subject: str = const("s10", "IMoS subject test split (IMoS, Ghosh et al. 2023)")
    synthetic: SyntheticDataConfig = field(default_factory=SyntheticDataConfig)


@dataclass
class PreprocessConfig:
    target_dt: float = const(1.0 / 15.0, "root+wrist targets every 1/15 s from first contact (supp. Preprocessing)")
    max_clip_seconds: float = const(4.0, "clips capped at 4 s (supp. Preprocessing)")
    reference_window_seconds: float = const(1.0, "window after first contact searched for the hand pose reference")
    n_reference_neighbours: int = const(2, "extra references either side of the best frame")
    reference_neighbour_stride: int = const(4, "frames between neighbouring references (at 120 Hz)")
    reference_frame_step: int = const(4, "reference frames searched on the 30 Hz policy grid (every 4th frame from f0)")
    window_seconds: float = const(4.0, "sliding-window length for training clips")
    window_stride_seconds: float = const(0.5, "sliding-window stride")
    contact_threshold_m: float = const(0.005, "contact distance (5 mm, supp. Metric details)")
    refine_iterations: int = scale(50, "contact/penetration refinement steps (SPEC decision 5)")
    refine_lr: float = const(0.03, "refinement (Adam) step size")
    refine_pose_weight: float = const(1.0, "stay close to the captured pose")
    refine_contact_weight: float = const(10.0, "pull target-contact vertices to the surface")
    refine_penetration_weight: float = const(30.0, "push penetrating vertices out")
    refine_surface_points: int = scale(2000, "object surface samples for the refinement's signed distance")
    align_joint: int = const(54, "SMPL-X joint for the object/table offset: 54 = right_thumb3 (supp.: 'thumb joints')")
    test_approach_seconds: float = const(2.0, "a test clip starts this long before the first contact (chosen)")
    pose_stats_percentiles: list = const([1.0, 99.0], "robust joint-angle range written to pose_stats.npz")


@dataclass
class HumanoidConfig:
    density: float = const(1000.0, "kg/m^3, body density for hull-volume masses (supp. Simulation environment)")
    limit_margin_rad: float = const(0.1, "margin added either side of the data's pose range")
    kp_body: float = const(500.0, "PD stiffness, body (not in the paper: ProtoMotions-like, NOTES.md)")
    kd_body: float = const(50.0, "PD damping, body")
    kp_hand: float = const(20.0, "PD stiffness, fingers")
    kd_hand: float = const(2.0, "PD damping, fingers")
    action_scale_body: float = const(1.0, "k_s for the body (theta_hat = theta_ref + k_s a)")
    action_scale_hand: float = const(0.5, "k_s for the hand")
    drop_joint_prefixes: list = const(["jaw", "left_eye", "right_eye", "left_index", "left_middle", "left_pinky",
                                       "left_ring", "left_thumb"],
                                      "SMPL-X joints without a body (paper supp.: no jaw/eyes, no left fingers)")
    welded_joints: list = const(["left_wrist"], "bodies kept without DoF (paper: 57 body DoF = 19 joints)")
    collision_shapes: dict = const({}, "collision primitive per body kind (paper supp.: hulls only for ankles/feet)")
    default_limits_deg: dict = const({}, "anatomical limits (left side, x/y/z hinge) used without data")
    limit_stat: str = const("minmax", "'minmax' or 'percentile' of the data's hinge angles")
    limits_include_anatomical: bool = const(True, "join the data's limits with default_limits_deg (issue 18)")
    pd_gain_mode: str = const("gravity", "'gravity' (kp = max(I w^2, M g r / sag)), 'natural_frequency' (kp = I w^2) or 'fixed'")
    pd_sag_rad: float = const(0.005, "gravity gains: static sag of a hinge under its subtree's weight (rad)")
    pd_omega_body: float = const(25.0, "natural frequency of body hinges (rad/s)")
    pd_omega_hand: float = const(40.0, "natural frequency of finger hinges (rad/s): their grip sets it")
    pd_zeta: float = const(1.0, "damping ratio (1 = critical)")
    armature_body: float = const(0.01, "joint armature of body hinges (kg m^2)")
    armature_hand: float = const(0.001, "joint armature of finger hinges (kg m^2)")
    rest_contact_margin_m: float = const(0.002, "body pairs closer than this at rest never collide")
    rest_contact_poses_deg: list = const([{"left_shoulder_z": -75.0, "right_shoulder_z": 75.0}], "poses ({hinge: deg}) whose self-contacts are excluded too (arms lowered)")


@dataclass
class SimConfig:
    sim_hz: int = const(120, "physics rate (supp. Simulation environment)")
    policy_hz: int = const(30, "policy rate (Sec. 5.1)")
    njmax: int = scale(400, "constraint buffer per world (NOTES.md)")
    nconmax: int = scale(192, "contact buffer per world (100 in NOTES.md overflowed the broadphase with the bone-aligned primitives: 104 needed at rest)")
    table_height: float = const(0.75, "table top height when the data gives none (m)")
    object_density: float = const(500.0, "constant object density (kg/m^3, supp.)")
    hand_root_body: str = const("right_wrist", "MJCF body whose subtree is the right hand (contact sensing, hand DoF)")
    table_size: list = const([1.0, 0.8, 0.05], "table box full extents (m) when the data has no table mesh")
    humanoid_table_collision: bool = const(False, "paper supp.: humanoid-table collisions disabled")
    hand_prior_self_collision: bool = const(True, "paper supp.: finger self-collision on for the hand prior")
    friction: float = const(1.0, "Coulomb friction of table and object shapes (not given: chosen)")
    armature: float = const(0.0, "minimum joint armature (kg m^2) added to every actuated DoF")
    solver_iterations: int = const(20, "MuJoCo Newton-solver iterations (chosen)")
    ls_iterations: int = const(10, "MuJoCo line-search iterations (chosen)")
    tolerance: float = const(1e-8, "MuJoCo solver tolerance (MuJoCo default 1e-8); all worlds iterate until every world converges")
    ls_tolerance: float = const(0.01, "MuJoCo line-search tolerance (MuJoCo default 0.01)")
    body_self_collision: bool = const(True, "collisions between non-adjacent humanoid bodies outside the hand")
    cone: str = const("elliptic", "MuJoCo friction cone (elliptic: impratio > 1 applies cleanly)")
    impratio: float = const(10.0, "MuJoCo frictional-to-normal impedance ratio: > 1 = stiffer friction, less grasp slip")
    integrator: str = const("implicitfast", "MuJoCo integrator (implicit PD damping, NOTES.md)")
    enable_multiccd: bool = const(True, "up to 4 contacts per convex pair: a single hull rests flat (NOTES.md)")
    max_joint_speed: float = const(1000.0, "NaN guard: a world faster than this (rad/s or m/s) is reset")


@dataclass
class ObjectsConfig:
    target_faces: int = scale(2000, "quadric decimation target (faces) of the visual/mass mesh")
    coacd_threshold: float = scale(0.1, "CoACD concavity threshold (smaller = more hulls, slower)")
    coacd_max_convex_hull: int = scale(16, "CoACD cap on hulls per object (-1 = none)")
    coacd_preprocess_resolution: int = scale(30, "CoACD manifold preprocessing resolution")
    coacd_resolution: int = scale(1000, "CoACD sampling resolution")
    coacd_mcts_iterations: int = scale(60, "CoACD MCTS iterations")
    max_hull_vertices: int = const(64, "vertices kept per hull (MuJoCo convex mesh limit is generous)")
    seed: int = const(0, "CoACD seed (same seed -> same hulls)")


@dataclass
class PriorConfig:
    num_envs: int = scale(8192, "parallel worlds (Sec. 5.1: 8192 for the priors)")
    max_iterations: int = scale(40000, "PPO epochs (Sec. 5.1: 40k)")
    steps_per_env: int = const(32, "rollout horizon per update (Sec. 5.1)")
    learning_rate: float = const(2e-5, "Adam (Sec. 5.1)")
    gamma: float = const(0.99, "discount (Sec. 5.1)")
    lam: float = const(0.95, "GAE lambda (ASE default)")
    actor_hidden: list = const([1024, 1024, 512, 512], "Sec. 4.1")
    disc_hidden: list = const([1024, 1024, 512], "discriminator/encoder trunk (Sec. 4.1)")
    latent_dim: int = const(64, "ASE default (SPEC decision 3)")
    latent_steps_min: int = const(1, "latent resampled every randint(1,150) steps (ASE)")
    latent_steps_max: int = const(150, "")
    disc_reward_weight: float = const(0.5, "ASE default (SPEC decision 3)")
    enc_reward_weight: float = const(0.5, "ASE default (SPEC decision 3)")
    gradient_penalty: float = const(5.0, "ASE default")
    logit_reg: float = const(0.01, "ASE default")
    disc_weight_decay: float = const(1e-4, "ASE default")
    disc_coef: float = const(5.0, "ASE default")
    enc_coef: float = const(5.0, "ASE default")
    diversity_bonus: float = const(0.01, "ASE default")
    action_std: float = const(0.0550, "exp(-2.9), fixed (ASE)")
    num_mini_batches: int = scale(16, "PPO minibatches (paper scale: 8192*32/16 = 16384 samples each, ASE)")
    num_learning_epochs: int = const(6, "ASE default")
    save_interval: int = scale(500, "checkpoint every N iterations")
    critic_hidden: list = const([1024, 1024, 512, 512], "critic MLP (ASE: same as the actor)")
    activation: str = const("relu", "ReLU after every layer (Sec. 4.3)")
    obs_normalization: bool = const(True, "running mean/std of policy inputs (ASE normalize_input)")
    clip_param: float = const(0.2, "PPO ratio clip (ASE e_clip)")
    value_loss_coef: float = const(5.0, "ASE critic_coef")
    use_clipped_value_loss: bool = const(False, "ASE clip_value False")
    entropy_coef: float = const(0.0, "ASE: no entropy bonus (rsl-rl default 0.01)")
    max_grad_norm: float = const(1.0, "rsl-rl always clips; ASE grad_norm 1.0")
    task_reward_weight: float = const(1.0, "r_b = r_xi^b + r_reg^b + style + enc (supp.): task terms weight 1")
    disc_reward_scale: float = const(2.0, "ASE disc_reward_scale: 0.5 x 2 = the paper's unit weight on -log(1-D)")
    enc_reward_scale: float = const(1.0, "ASE enc_reward_scale")
    style_eps: float = const(1e-4, "-log(max(1 - sigmoid(D), 1e-4)) (ASE)")
    diversity_target: float = const(1.0, "ASE amp_diversity_tar")
    demo_buffer_size: int = scale(200000, "demo (s, s') pairs kept (ASE 200k)")
    replay_buffer_size: int = scale(200000, "policy (s, s') pairs replayed to the discriminator (ASE 200k)")
    disc_normalize_input: bool = const(True, "running mean/std of discriminator inputs (ASE)")


@dataclass
class PriorEnvConfig:
    """Skill-prior task environments (tasks/envs): episodes, terminations, targets, body subsets."""
    episode_seconds: float = const(10.0, "episode time-out (ASE: 300 steps at 30 Hz)")
    fall_height_m: float = const(0.5, "body/full-body prior: a fall ends the episode when the root is below this (chosen)")
    target_lookahead_s: float = const(1.0 / 15.0, "body prior: targets = reference root/wrist this far ahead (supp. 1/15 s)")
    park_position: list = const([50.0, 0.0, 0.0], "priors: where the unused table and (pinned) object are put (m)")
    root_body: str = const("pelvis", "root body name (t_b, h_b)")
    hand_tip_bodies: list = const(["right_thumb3", "right_index3", "right_middle3", "right_ring3", "right_pinky3"],
                                  "x_h^D: fingertip joints (supp. A.1)")
    body_key_bodies: list = const(["left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_knee",
                                   "right_knee", "left_ankle", "right_ankle", "left_foot", "right_foot"],
                                  "x_b^D key joints (supp. A.1)")
    min_segment_frames: int = const(3, "reference segments shorter than this (policy-rate frames) are dropped")
    # body-prior targets (issue 13, docs/decisions.md "Priors")
    target_source: str = const("random", "body prior targets: 'random' (supp. 'randomly sampled') or 'reference' "
                                         "(the reference root/wrist target_lookahead_s ahead)")
    target_root_min_m: float = const(0.0, "random root target: distance from the root ~ U(min, max) (m)")
    target_root_max_m: float = const(2.0, "covers the 1-2 m approach distances (data.synthetic.walk_distance_range)")
    target_wrist_center_body: str = const("right_shoulder", "random wrist target: ball centred at this body's "
                                                            "rest offset from the root target")
    target_wrist_reach_m: float = const(0.6, "random wrist target: ball radius (arm's reach, m)")
    target_resample_min_s: float = const(1.0, "random targets resampled after U(min, max) s")
    target_resample_max_s: float = const(3.0, "")


@dataclass
class BodyPriorRewardConfig:
    beta_b: float = const(0.2, "supp. body-prior trajectory reward")
    beta_h: float = const(0.005, "supp.")
    alpha_b: float = const(2.0, "supp.")
    alpha_h: float = const(3.0, "supp.")
    v_wrist_ref: float = const(0.8, "r_reg^b = 1 - min(exp(|v_wrist| - 0.8), 10) (SPEC decision 1)")
    r_reg_cap: float = const(10.0, "")
    kernel_as_printed: bool = const(False, "distance kernel min(d,beta)-beta as printed (flat outside beta); "
                                           "default clamp(d-beta,0) (SPEC decision 8)")


@dataclass
class HOIRewardWeights:
    """Per-term weights of r_T (summed by ``tasks.hoi_reward.weighted_sum``); 0 drops a term."""
    r_x: float = const(1.0, "supp.: r_T = r_x + r_theta + r_c + r_xi + r_reg (no weights printed: 1.0)")
    r_theta: float = const(1.0, "supp. (1.0)")
    r_c_mask: float = const(1.0, "supp.: r_c = r_c,mask + r_c,force + r_c,tab (1.0)")
    r_c_force: float = const(1.0, "supp. (1.0)")
    r_c_tab: float = const(1.0, "supp. (1.0)")
    r_xi: float = const(1.0, "supp. (1.0)")
    r_reg: float = const(1.0, "supp. (1.0)")


@dataclass
class HOIRewardConfig:
    w_task: float = const(0.9, "w_T (ASE high-level default, SPEC decision 3)")
    w_style: float = const(0.1, "w_S")
    beta_x: float = const(0.01, "m, static grasp position (supp.)")
    beta_theta: float = const(0.1, "rad, static grasp rotation (supp.)")
    beta_c: float = const(15.0, "contact force scale x object mass (supp.)")
    beta_b: float = const(0.01, "HOI trajectory reward (supp.)")
    beta_h: float = const(0.01, "")
    alpha_b: float = const(1.25, "")
    alpha_h: float = const(3.0, "")
    alpha_s: float = const(0.008, "")
    r_x_w_all: float = const(0.5, "r_x = 0.5 exp(-1.25 dx_all) + exp(-1.5 dx_wrist) (supp.)")
    r_x_alpha_all: float = const(1.25, "supp.")
    r_x_alpha_wrist: float = const(1.5, "supp.")
    r_theta_alpha: float = const(2.5, "r_theta = exp(-2.5 dq) (supp.)")
    c_mask_alpha: float = const(1.6, "r_c,mask = 1 - exp(-1.6 c_mask) (supp.)")
    force_alpha: float = const(0.25, "r_c,force = exp(0.25 eta_force) (supp.)")
    contact_force_threshold: float = const(0.0, "N; contact when force > this (supp.: > 0)")
    reach_radius: float = const(0.12, "m; target reached -> next target (TTR radius, supp. metrics; chosen)")
    hand_fd_order: int = const(2, "r_reg finite-difference order of t_h (supp. prints t_ddot_h)")
    eta_far: float = const(0.5, "m; phase states (supp. Motion-Phase)")
    eta_near: float = const(0.2, "m")
    eta_rise: float = const(0.03, "m")
    eta_states: int = const(6, "six states -> 0.0, 0.2, ..., 1.0")
    style_eps: float = const(1e-4, "-log(max(1 - D, eps)) (ASE)")
    kernel_as_printed: bool = const(False, "distance kernel min(d,beta)-beta as printed (flat outside beta); "
                                           "default clamp(d-beta,0) (SPEC decision 8)")
    weights: HOIRewardWeights = field(default_factory=HOIRewardWeights)


@dataclass
class HOIConfig:
    num_envs: int = scale(2048, "Sec. 5.1: 2048")
    max_iterations: int = scale(190000, "Sec. 5.1: 190k epochs")
    stage1_fraction: float = const(0.5, "share of the iterations spent in stage 1 (object fixed)")
    steps_per_env: int = const(32, "Sec. 5.1")
    learning_rate: float = const(2e-5, "Sec. 5.1")
    gamma: float = const(0.99, "Sec. 5.1")
    actor_hidden: list = const([1024, 512, 256], "3-layer MLP (Sec. 4.2); sizes not given: ASE's high-level policy")
    reference_noise_m: float = const(0.03, "uniform +-30 mm on hand pose references (supp.)")
    target_noise_m: float = const(0.002, "uniform +-2 mm on trajectory targets (supp.)")
    object_pos_noise_m: float = scale(0.05, "object position noise (not given: chosen)")
    object_yaw_noise_rad: float = scale(0.5, "object yaw noise (not given: chosen)")
    save_interval: int = scale(500, "")
    lam: float = const(0.95, "GAE lambda (ASE default)")
    critic_hidden: list = const([1024, 512, 256], "critic as the actor (chosen)")
    activation: str = const("relu", "chosen, as the priors")
    obs_normalization: bool = const(True, "ASE normalize_input")
    action_std: float = const(0.1, "constant std of z_b, z_h, targets (paper: constant; value chosen)")
    num_mini_batches: int = scale(4, "2048*32/4 = 16384 samples per minibatch (ASE-sized)")
    num_learning_epochs: int = const(6, "ASE default")
    clip_param: float = const(0.2, "ASE e_clip")
    value_loss_coef: float = const(5.0, "ASE critic_coef")
    entropy_coef: float = const(0.0, "ASE: none")
    max_grad_norm: float = const(1.0, "ASE grad_norm")
    target_guidance_weight: float = const(1.0, "weight of L_xi in the actor loss (paper silent: chosen)")
    episode_seconds: float = const(4.0, "HOI episode time-out; reference motions are <= 4 s (supp. Preprocessing)")
    drop_height_m: float = const(0.1, "object dropped = 10 cm below its start -> early termination (chosen)")
    train_object: str = scale("", "'' = every train object of the split (one per block of worlds); a name = only it")
    max_clips: int = scale(0, "train clips per object used (0 = all)")
    reward: HOIRewardConfig = field(default_factory=HOIRewardConfig)


@dataclass
class EvalConfig:
    success_hold_seconds: float = const(0.5, "object not dropped within 0.5 s (supp. Metric details)")
    foot_skate_m_per_frame: float = const(0.01, "1 cm per frame, horizontal")
    contact_m: float = const(0.005, "5 mm")
    ttr_radius_m: float = const(0.12, "12 cm")
    ttr_seconds: float = const(0.2, "within 0.2 s")
    voxel_pitch_m: float = const(0.005, "IV voxel pitch (GraspTTA lineage)")
    smoothing_sigma_frames: float = const(2.0, "Gaussian smoothing of the output (not given: chosen)")
    max_test_clips: int = scale(0, "0 = all")
    fs_reference_fps: float = const(30.0, "frame rate at which '1 cm per frame' holds (GOAL's 30 fps)")
    ground_z_m: float = const(0.0, "floor height (GRAB: z-up, floor at 0)")
    success_support_tol_m: float = const(0.01, "object counts as resting on table/ground within this gap (chosen)")
    interpenetration_frames: int = const(5, "IV/ID frames per phase (supp. Metric details)")
    winding_threshold: float = const(0.5, "generalised winding number above which a point is inside")
    ttr_mode: str = const("sequential", "'sequential' (next target after reach or timeout, Sec. 5.2) or 'timed'")
    hand_joint_ids: list = const([21] + list(range(40, 55)), "SMPL-X joints whose LBS region is the right hand")
    baselines_dir: str = scale("data/baselines", "folder of GOAL/IMoS outputs (docs/baselines.md)")
    baselines: list = const([["goal", "approaching", "goal_test"], ["imos", "manipulation", "s10_test"]],
                            "[name, phase it covers, test split] per kinematic baseline (Sec. 5.3)")
    paper_reported: str = const("configs/paper_reported.yaml", "the paper's printed numbers")
    geometry_backend: str = scale("warp", "inside tests/distances: 'warp' (BVH, fast) or 'numpy' (reference)")
    hold_table_xy_m: list = const([50.0, 0.0], "kinematic success test: the table moved this far away ('without a table')")
    hold_close_offset_rad: float = const(0.4, "kinematic success test: finger PD targets closed this far beyond the pose (docs/decisions.md)")
    hold_grasp_frame: str = const("reference", "kinematic success test, approaching: 'reference' (the clip's best hand reference) or 'boundary' (first contact)")


@dataclass
class ReportConfig:
    video_clips: int = scale(3, "rollouts per test split drawn in reports/<p>/videos/<split>.gif")
    video_frame_stride: int = const(3, "policy frames per GIF frame")
    video_fps: int = const(10, "GIF frames per second")
    video_dpi: int = const(80, "GIF resolution (file size)")
    video_object_points: int = const(400, "object mesh vertices drawn per frame")
    video_max_bytes: int = const(2_000_000, "largest GIF the report stage accepts")


@dataclass
class VariantConfig:
    name: str = "full"
    decoupling: bool = True
    two_stage: bool = True
    target_guidance: bool = True


@dataclass
class PriorEvalConfig:
    """Skill evaluation of the frozen priors (stage evaluate_priors, issue 13)."""
    num_envs: int = scale(64, "worlds per evaluation (each a random latent z)")
    body_seconds: float = scale(20.0, "body: rollout length per world (episodes of prior_env.episode_seconds restart inside)")
    seed_offset: int = const(1000, "held-out seed = run.seed + this (targets, latents: not the training draws)")
    heldout_split: str = const("goal_test", "hand: held-out reference clips (style) and probe objects/poses")
    target_hold_s: float = const(2.5, "body: each held-out random target is held this long; its error is read at the end")
    within_m: list = const([0.1, 0.2], "body: fractions of targets reached within these distances (m)")
    style_steps: int = scale(60, "hand: rollout steps whose (s, s') pairs the discriminator scores")
    grasp_seconds: float = const(2.0, "hand grasp probe: rollout length from the open hand next to the object")
    grasp_min_contacts: int = const(3, "hand grasp probe: a latent closes on the object with >= this many finger-object contacts")


@dataclass
class RenderConfig:
    clips: int = scale(0, "rollouts per test split rendered and exported by render_rollouts (0 = all evaluated)")
    view_width: int = const(384, "pixels per view (two views a row: hand-and-object, hand close-up)")
    view_height: int = const(288, "pixels per view")
    closeup_m: float = const(0.45, "distance of the close-up camera from the hand centroid (m)")
    mp4_crf: int = const(28, "H.264 constant rate factor of the MP4s (higher: smaller files)")
    gif_stride: int = const(3, "policy frames per GIF frame")
    gif_scale: float = const(0.6, "GIF size relative to one view (the GIF shows the rollout's hand-and-object view)")
    gif_colors: int = const(48, "GIF palette size (one palette for all frames)")
    max_bytes: int = const(3_000_000, "largest total size of one split's renders (MP4 + GIF + PNG) the stage accepts")
    force_scale_m_per_n: float = const(0.01, "arrow length per newton of contact force in the rerun recordings")


@dataclass
class Config:
    profile: str = scale("smoke", "name of the scale profile")
    run: RunConfig = field(default_factory=RunConfig)
    data: DataConfig = field(default_factory=DataConfig)
    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    humanoid: HumanoidConfig = field(default_factory=HumanoidConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    objects: ObjectsConfig = field(default_factory=ObjectsConfig)
    hand_prior: PriorConfig = field(default_factory=PriorConfig)
    body_prior: PriorConfig = field(default_factory=PriorConfig)
    fullbody_prior: PriorConfig = field(default_factory=PriorConfig)
    body_prior_reward: BodyPriorRewardConfig = field(default_factory=BodyPriorRewardConfig)
    prior_env: PriorEnvConfig = field(default_factory=PriorEnvConfig)
    hoi: HOIConfig = field(default_factory=HOIConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    report: ReportConfig = field(default_factory=ReportConfig)
    prior_eval: PriorEvalConfig = field(default_factory=PriorEvalConfig)
    variant: VariantConfig = field(default_factory=VariantConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
