"""Typed configuration: one dataclass per concern. Types, permissions and help only: no values.

Every value lives in ``configs/base.yaml``, once, with the paper equation/table (or the decision)
it comes from; ``config.loader`` builds the typed ``Config`` from it and fails, naming the file and
the dotted key, when base.yaml lacks a field or has one the schema does not declare. A field here
says only its type, whether a scale profile may change it, and what it means:

    learning_rate: float = const("Adam step (Sec. 5.1)")     # a constant of the method
    num_envs: int = scale("parallel worlds")                  # a scale key: profiles may change it
    reward: HOIRewardConfig                                   # a nested section

Fields marked ``scale()`` are the only ones a scale profile (``configs/profiles/*.yaml``) may
change; ablation variants (``configs/ablations/*.yaml``) may change only the method keys of ``config.ablations.ABLATION_KEYS``.
An old-style field that still carries a value (``const(0.5, "help")``) loads (base.yaml's value is
the one used) but fails ``tests/config/test_config.py``: ``python scripts/schema_values_to_yaml.py``
moves it to the new style after checking that base.yaml holds the same value.
"""
from __future__ import annotations

from dataclasses import MISSING, dataclass, field
from typing import Any, Optional

LEGACY = "legacy_value"   # metadata key: the value an old-style field still carries (see the module doc)


def _declare(is_scale: bool, args: tuple, help: Optional[str]) -> Any:
    """A field with no default: the loader fills every field from configs/base.yaml."""
    meta: dict = {"scale": is_scale}
    if help is None and len(args) == 1 and isinstance(args[0], str):
        help, args = args[0], ()                      # new style: const("help")
    if len(args) == 2 and help is None:
        (value, help), args = args, ()                # old style: const(value, "help")
        meta[LEGACY] = value
    elif len(args) == 1:                              # old style: const(value) / const(value, help=...)
        meta[LEGACY] = args[0]
    elif args:
        raise TypeError(f"const()/scale() take the help text only (got {len(args)} arguments); the value goes "
                        "in configs/base.yaml")
    meta["help"] = help or ""
    return field(default=MISSING, metadata=meta)


def scale(*args: Any, help: Optional[str] = None) -> Any:
    """A field a scale profile may override (sizes, counts, iterations, devices): ``scale("help")``."""
    return _declare(True, args, help)


def const(*args: Any, help: Optional[str] = None) -> Any:
    """A constant of the method, fixed across profiles: ``const("help")``."""
    return _declare(False, args, help)


@dataclass
class RunConfig:
    seed: int = const("global seed; same seed + same CPU run = same numbers")
    device: str = scale("'cpu', 'cuda' or 'cuda:N'; stages check that it exists")


@dataclass
class SyntheticDataConfig:
    n_subjects: int = scale("synthetic subjects s1..sN; the last one plays GRAB's s10 (IMoS test subject)")
    sequences_per_object: int = scale("sequences per (subject, object) pair")
    train_objects: list = const("procedural stand-ins for GRAB training objects")
    test_objects: list = const("GOAL test objects (procedural stand-ins)")
    max_objects_per_subject: int = scale("0 = every object for every subject; else a seeded subset")
    seq_seconds: float = const("length of a generated sequence")
    workers: int = scale("processes generating sequences and running the grasp check (files do not depend on it)")
    test_subject_sequences_per_object: int = scale("sequences per object of the last subject (s10, the IMoS test "
                                                   "subject: both test splits); 0 = sequences_per_object")
    grasp_check_attempts: int = const("candidates per planned *training* sequence checked in the simulator before "
                                      "it is dropped (0: no check); test sequences are never checked")
    grasp_check_close_offset_rad: float = const("training-data plausibility check only: finger PD targets closed this "
                                                "far beyond the pose (docs/decisions.md)")
    intents: list = const("GRAB motion intents drawn per sequence")
    betas_std: float = const("synthetic subject betas ~ N(0, std)")
    object_pitch_m: float = const("SDF grid pitch for the procedural object meshes")
    object_max_faces: int = const("decimation target for the object meshes")
    table_size: list = const("table box x, y, thickness (m)")
    object_yaw_range: float = const("object yaw on the table ~ U(-r, r) rad")
    object_lateral_range: list = const("object y on the table (m)")
    object_inset_range: list = const("object distance from the near table edge (m)")
    stand_distance_range: list = const("final pelvis distance from the table edge (m)")
    stand_lateral_range: list = const("final pelvis y minus object y (object on the right)")
    heading_range: float = const("final heading ~ U(-r, r) rad (0 = facing the table)")
    walk_distance_range: list = const("walk start 1-2 m from the final standing point")
    approach_angle_range: float = const("start direction spread around straight behind (rad)")
    walk_speed: float = const("mean walking speed (m/s)")
    turn_seconds: float = const("heading blends into the final heading over the last t s")
    hip_amplitude: float = const("hip flexion amplitude (rad)")
    foot_lift_m: float = const("swing foot lift at mid-swing (m)")
    arm_swing: float = const("shoulder swing amplitude (rad)")
    arm_down_angle: float = const("shoulder adduction from the T-pose to arms down (rad)")
    elbow_rest: float = const("elbow flexion while walking (rad)")
    bob_amplitude: float = const("walking hip height below the straight leg at the longest step (m): knees never lock")
    pelvis_drop: float = const("pelvis below its T-pose height while walking (m)")
    reach_seconds: float = const("walk end to grasp")
    close_seconds: float = const("finger closure duration")
    lift_seconds: float = const("closure end to lifted")
    lift_height_range: list = const("lift height (m)")
    move_key_seconds: float = const("IK keyframe spacing of the move phase")
    move_offsets: list = const("wrist displacement after the lift, one per entry of intents, person frame (x fwd, y "
                               "left, z up)")
    move_jitter_m: float = const("uniform jitter on the move displacement (m)")
    move_twist_range: float = const("wrist twist about the finger axis during the move (rad)")
    top_grasp_below_m: float = const("objects lower than this get a top grasp, others a side grasp")
    side_grasp_azimuth: float = const("side grasp palm turned from sideways towards forward (rad)")
    grasp_height_fraction: float = const("side grasp height above the object centre, x half height")
    palm_gap_m: float = const("palm surface to object surface at the grasp (m)")
    pregrasp_offset_m: float = const("pre-grasp wrist back along the approach (m)")
    pregrasp_lift_m: float = const("pre-grasp wrist raised (m)")
    finger_flex: list = const("max flexion of finger segments 1-3 (rad)")
    thumb_flex: list = const("max flexion of thumb segments 1-3 (rad)")
    thumb_open: list = const("thumb segments 1-3 turned away from the palm in the pre-grasp shape, before the "
                             "hand is placed (rad; closure 0 of the thumb)")
    closure_steps: int = const("finger closure search steps (SMPL-X forward passes)")
    closure_bisections: int = const("bisection refinements of the closure")
    touch_m: float = const("a finger stops when a vertex is this close to the surface (m; < 0: that deep inside)")
    contact_m: float = const("contact label distance (5 mm, GRAB/supp. Metric details)")
    ik_iterations: int = const("Adam steps of the arm IK")
    ik_lr: float = const("Adam step of the arm IK")
    ik_pos_scale: float = const("IK position tolerance scale (m)")
    ik_rot_scale: float = const("IK rotation tolerance scale (Frobenius)")
    ik_mobility: list = const("IK mobility per joint and rest axis (x, y, z): spine1-3 (flexion about x), right "
                              "collar, shoulder, elbow (flexion about y), wrist")


@dataclass
class DataConfig:
    source: str = scale("'auto' (GRAB if grab_root is set, else synthetic), 'grab' or 'synthetic'")
    grab_root: Optional[str] = scale("folder holding GRAB's grab/, tools/ (see README)")
    smplx_model_dir: Optional[str] = scale("folder with smplx/SMPLX_NEUTRAL.npz (or the file itself)")
    framerate: int = const("GRAB capture rate (Hz)")
    goal_test_objects: list = const("GOAL object test split (GOAL, Taheri et al. 2022)")
    imos_test_subject: str = const("IMoS subject test split (IMoS, Ghosh et al. 2023)")
    synthetic: SyntheticDataConfig


@dataclass
class PreprocessConfig:
    target_dt: float = const("root+wrist targets every 1/15 s from first contact (supp. Preprocessing)")
    max_clip_seconds: float = const("clips capped at 4 s (supp. Preprocessing)")
    reference_window_seconds: float = const("window after first contact searched for the hand pose reference")
    n_reference_neighbours: int = const("extra references either side of the best frame")
    reference_neighbour_stride: int = const("frames between neighbouring references (at 120 Hz)")
    reference_frame_step: int = const("reference frames searched on the 30 Hz policy grid (every 4th frame from f0)")
    window_seconds: float = const("sliding-window length for training clips")
    window_stride_seconds: float = const("sliding-window stride")
    contact_threshold_m: float = const("contact distance (5 mm, supp. Metric details)")
    refine_iterations: int = scale("contact/penetration refinement steps (SPEC decision 5)")
    refine_lr: float = const("refinement (Adam) step size")
    refine_pose_weight: float = const("stay close to the captured pose")
    refine_contact_weight: float = const("pull target-contact vertices to the surface")
    refine_penetration_weight: float = const("push penetrating vertices out")
    refine_surface_points: int = scale("object surface samples for the refinement's signed distance")
    align_joint: int = const("SMPL-X joint for the object/table offset: 54 = right_thumb3 (supp.: 'thumb joints')")
    test_approach_seconds: float = const("a test clip starts this long before the first contact (chosen)")
    pose_stats_percentiles: list = const("robust joint-angle range written to pose_stats.npz")
    workers: int = scale("processes preprocessing the sequences, one sequence a job (files do not depend on it)")


@dataclass
class HumanoidConfig:
    density: float = const("kg/m^3, body density for hull-volume masses (supp. Simulation environment)")
    limit_margin_rad: float = const("margin added either side of the data's pose range")
    kp_body: float = const("PD stiffness, body (not in the paper: ProtoMotions-like, NOTES.md)")
    kd_body: float = const("PD damping, body")
    kp_hand: float = const("PD stiffness, fingers")
    kd_hand: float = const("PD damping, fingers")
    action_scale_body: float = const("k_s for the body (theta_hat = theta_ref + k_s a)")
    action_scale_hand: float = const("k_s for the hand")
    drop_joint_prefixes: list = const("SMPL-X joints without a body (paper supp.: no jaw/eyes, no left fingers)")
    welded_joints: list = const("bodies kept without DoF (paper: 57 body DoF = 19 joints)")
    collision_shapes: dict = const("collision primitive per body kind (paper supp.: hulls only for ankles/feet)")
    default_limits_deg: dict = const("anatomical limits (left side, x/y/z hinge) used without data")
    limit_stat: str = const("'minmax' or 'percentile' of the data's hinge angles")
    limits_include_anatomical: bool = const("join the data's limits with default_limits_deg (issue 18)")
    pd_gain_mode: str = const("'gravity' (kp = max(I w^2, M g r / sag)), 'natural_frequency' (kp = I w^2) or 'fixed'")
    pd_sag_rad: float = const("gravity gains: static sag of a hinge under its subtree's weight (rad)")
    pd_omega_body: float = const("natural frequency of body hinges (rad/s)")
    pd_omega_hand: float = const("natural frequency of finger hinges (rad/s): their grip sets it")
    pd_zeta: float = const("damping ratio (1 = critical)")
    armature_body: float = const("joint armature of body hinges (kg m^2)")
    armature_hand: float = const("joint armature of finger hinges (kg m^2)")
    finger_effort_limit: float = const("effort limit of every finger hinge's actuator (N m; 0 = unlimited; issue 24)")
    rest_contact_margin_m: float = const("body pairs closer than this at rest never collide")
    rest_contact_poses_deg: list = const("poses ({hinge: deg}) whose self-contacts are excluded too (arms lowered)")


@dataclass
class SimConfig:
    sim_hz: int = const("physics rate (supp. Simulation environment)")
    policy_hz: int = const("policy rate (Sec. 5.1)")
    njmax: int = scale("constraint buffer per world (NOTES.md)")
    njmax_rows_per_contact: int = scale("njmax is at least this x nconmax + DoF (4 = today; 0 = njmax as given, "
                                        "e.g. sized from a measured peak: stages/bench_contacts.py --peak)")
    nconmax: int = scale("contact buffer per world (100 in NOTES.md overflowed the broadphase with the bone-aligned "
                         "primitives: 104 needed at rest)")
    table_height: float = const("table top height when the data gives none (m)")
    object_density: float = const("constant object density (kg/m^3, supp.)")
    hand_root_body: str = const("MJCF body whose subtree is the right hand (contact sensing, hand DoF)")
    table_size: list = const("table box full extents (m) when the data has no table mesh")
    humanoid_table_collision: bool = const("paper supp.: humanoid-table collisions disabled")
    hand_prior_self_collision: bool = const("paper supp.: finger self-collision on for the hand prior")
    friction: float = const("Coulomb friction of table and object shapes (not given: chosen)")
    armature: float = const("minimum joint armature (kg m^2) added to every actuated DoF")
    solver_iterations: int = const("MuJoCo Newton-solver iterations (chosen)")
    ls_iterations: int = const("MuJoCo line-search iterations (chosen)")
    tolerance: float = const("MuJoCo solver tolerance (MuJoCo default 1e-8); all worlds iterate until every world "
                             "converges")
    ls_tolerance: float = const("MuJoCo line-search tolerance (MuJoCo default 0.01)")
    body_self_collision: bool = const("collisions between non-adjacent humanoid bodies outside the hand")
    cone: str = const("MuJoCo friction cone (elliptic: impratio > 1 applies cleanly)")
    impratio: float = const("MuJoCo frictional-to-normal impedance ratio: > 1 = stiffer friction, less grasp slip")
    finger_solref: list = const("MuJoCo solref [timeconst, dampratio] of the hand's geoms (issue 24)")
    finger_solimp: list = const("MuJoCo solimp [dmin, dmax, width, midpoint, power] of the hand's geoms (issue 24)")
    finger_solmix: float = const("MuJoCo solmix of the hand's geoms: their weight in the contact-parameter mix")
    integrator: str = const("MuJoCo integrator (implicit PD damping, NOTES.md)")
    enable_multiccd: bool = const("up to 4 contacts per convex pair: a single hull rests flat (NOTES.md)")
    max_hull_vertices: int = const("MuJoCo maxhullvert of the object hulls and the humanoid's mesh hulls (feet, "
                                   "ankles); 64 = newton's default")
    contact_margin: float = const("MuJoCo geom margin (m) of every shape; 0 = today (newton zeroes margins "
                                  "when box geoms exist under nativeccd/multiccd: a no-op for our humanoid)")
    max_joint_speed: float = const("NaN guard: a world faster than this (rad/s or m/s) is reset")


@dataclass
class ObjectsConfig:
    target_faces: int = scale("quadric decimation target (faces) of the visual/mass mesh")
    coacd_threshold: float = scale("CoACD concavity threshold (smaller = more hulls, slower)")
    coacd_max_convex_hull: int = scale("CoACD cap on hulls per object (-1 = none)")
    coacd_preprocess_resolution: int = scale("CoACD manifold preprocessing resolution")
    coacd_resolution: int = scale("CoACD sampling resolution")
    coacd_mcts_iterations: int = scale("CoACD MCTS iterations")
    max_hull_vertices: int = const("vertices kept per hull (MuJoCo convex mesh limit is generous)")
    seed: int = const("CoACD seed (same seed -> same hulls)")


@dataclass
class PPOConfig:
    """PPO as rsl-rl runs it (OnPolicyRunner + PPO): each field is named as rsl-rl's own config key. One
    builder (rl.train.build_train_cfg) turns it into the train config of the priors and of the HOI policy."""
    num_steps_per_env: int = const("rollout horizon per update (runner key num_steps_per_env)")
    save_interval: int = scale("checkpoint every N iterations (runner key save_interval)")
    learning_rate: float = const("Adam step (algorithm key learning_rate)")
    schedule: str = const("'fixed' (the paper's constant learning rate) or rsl-rl's 'adaptive' (KL-based)")
    gamma: float = const("discount")
    lam: float = const("GAE lambda")
    num_learning_epochs: int = const("passes over each rollout")
    num_mini_batches: int = scale("minibatches per epoch (sized with num_envs x num_steps_per_env)")
    clip_param: float = const("PPO ratio clip")
    value_loss_coef: float = const("value-loss weight")
    entropy_coef: float = const("entropy bonus")
    max_grad_norm: float = const("gradient-norm clip (rsl-rl always clips)")
    use_clipped_value_loss: bool = const("PPO-clipped value loss")
    actor_hidden_dims: list = const("actor MLP hidden sizes (actor key hidden_dims)")
    critic_hidden_dims: list = const("critic MLP hidden sizes (critic key hidden_dims)")
    activation: str = const("MLP activation (actor/critic key activation)")
    obs_normalization: bool = const("running mean/std of the policy inputs (actor/critic key obs_normalization)")
    init_std: float = const("constant action std (distribution_cfg init_std; learn_std off)")
    use_mixed_precision: bool = scale("rsl-rl's bf16 autocast of PPO's update forward (+ the discriminator's; output "
                                      "layers fp32: rl.perf); issue-25 lever, off = today")
    fused_adam: bool = scale("torch.optim.Adam(fused=True) for the policy and discriminator (rl.perf); off = today")
    defer_loss_reads: bool = scale("read rsl-rl's per-minibatch losses once per update, not per minibatch (rl.perf); "
                                   "off = today")
    tf32_matmul: bool = scale("TF32 tensor-core matmuls on CUDA while the stage trains (rollout inference and update; "
                              "evaluation stays fp32; rl.perf); off = today; no effect on the CPU")
    init_at_random_ep_len: bool = const("rsl-rl's learn(init_at_random_ep_len): each world's first episode of a "
                                        "training process starts at a random step of its time-out, so the worlds "
                                        "do not all time out (and reset) in the same iteration (rl.runner)")


@dataclass
class PriorConfig:
    num_envs: int = scale("parallel worlds (Sec. 5.1: 8192 for the priors)")
    max_iterations: int = scale("PPO epochs (Sec. 5.1: 40k)")
    ppo: PPOConfig
    disc_hidden: list = const("discriminator/encoder trunk (Sec. 4.1)")
    latent_dim: int = const("ASE default (SPEC decision 3)")
    latent_steps_min: int = const("latent resampled every randint(1,150) steps (ASE)")
    latent_steps_max: int = const("")
    disc_reward_weight: float = const("ASE default (SPEC decision 3)")
    enc_reward_weight: float = const("ASE default (SPEC decision 3)")
    gradient_penalty: float = const("ASE default")
    logit_reg: float = const("ASE default")
    disc_weight_decay: float = const("ASE default")
    disc_coef: float = const("ASE default")
    enc_coef: float = const("ASE default")
    diversity_bonus: float = const("ASE default")
    task_reward_weight: float = const("r_b = r_xi^b + r_reg^b + style + enc (supp.): task terms weight 1")
    disc_reward_scale: float = const("ASE disc_reward_scale: 0.5 x 2 = the paper's unit weight on -log(1-D)")
    enc_reward_scale: float = const("ASE enc_reward_scale")
    style_eps: float = const("-log(max(1 - sigmoid(D), 1e-4)) (ASE)")
    diversity_target: float = const("ASE amp_diversity_tar")
    demo_buffer_size: int = scale("demo (s, s') pairs kept (ASE 200k)")
    replay_buffer_size: int = scale("policy (s, s') pairs replayed to the discriminator (ASE 200k)")
    disc_normalize_input: bool = const("running mean/std of discriminator inputs (ASE)")


@dataclass
class PriorEnvConfig:
    """Skill-prior task environments (tasks/envs): episodes, terminations, targets, body subsets."""
    episode_seconds: float = const("episode time-out (ASE: 300 steps at 30 Hz)")
    fall_height_m: float = const("body/full-body prior: a fall ends the episode when the root is below this (chosen)")
    target_lookahead_s: float = const("body prior: targets = reference root/wrist this far ahead (supp. 1/15 s)")
    park_position: list = const("priors: where the unused table and (pinned) object are put (m)")
    root_body: str = const("root body name (t_b, h_b)")
    hand_tip_bodies: list = const("x_h^D: fingertip joints (supp. A.1)")
    body_key_bodies: list = const("x_b^D key joints (supp. A.1)")
    min_segment_frames: int = const("reference segments shorter than this (policy-rate frames) are dropped")
    # body-prior targets (issue 13, docs/decisions.md "Priors")
    target_source: str = const("body prior targets: 'random' (supp. 'randomly sampled') or 'reference' (the "
                               "reference root/wrist target_lookahead_s ahead)")
    target_root_min_m: float = const("random root target: distance from the root ~ U(min, max) (m)")
    target_root_max_m: float = const("covers the 1-2 m approach distances (data.synthetic.walk_distance_range)")
    target_wrist_center_body: str = const("random wrist target: ball centred at this body's rest offset from the "
                                          "root target")
    target_wrist_reach_m: float = const("random wrist target: ball radius (arm's reach, m)")
    target_resample_min_s: float = const("random targets resampled after U(min, max) s")
    target_resample_max_s: float = const("")


@dataclass
class BodyPriorRewardConfig:
    kernel_as_printed: bool = const("distance kernel min(d,beta)-beta as printed (flat outside beta); default "
                                    "clamp(d-beta,0) (SPEC decision 8)")
    terms: dict = const("term -> {weight, the constants of its function}: the body priors' reward term table "
                        "(tasks/terms.py); a term registered with tasks.terms.reward_term joins with its block")


@dataclass
class HandPriorRewardConfig:
    terms: dict = const("term -> {weight, the constants of its function}: the hand prior's reward term table "
                        "(tasks/terms.py; the paper's has none: ASE rewards only)")


@dataclass
class HOIRewardConfig:
    w_task: float = const("w_T (ASE high-level default, SPEC decision 3)")
    w_style: float = const("w_S")
    contact_force_threshold: float = const("N; contact when force > this (supp.: > 0)")
    reach_radius: float = const("m; target reached -> next target (TTR radius, supp. metrics; chosen)")
    eta_far: float = const("m; phase states (supp. Motion-Phase)")
    eta_near: float = const("m")
    eta_rise: float = const("m")
    eta_states: int = const("six states -> 0.0, 0.2, ..., 1.0")
    style_eps: float = const("-log(max(1 - D, eps)) (ASE)")
    kernel_as_printed: bool = const("distance kernel min(d,beta)-beta as printed (flat outside beta); default "
                                    "clamp(d-beta,0) (SPEC decision 8)")
    terms: dict = const("term -> {weight, the constants of its function}: r_T = sum of weight x term (supp. B; "
                        "tasks/terms.py); weight 0 drops a term")


@dataclass
class HOIConfig:
    num_envs: int = scale("Sec. 5.1: 2048")
    max_iterations: int = scale("Sec. 5.1: 190k epochs")
    ppo: PPOConfig
    stage1_fraction: float = const("share of the iterations spent in stage 1 (object fixed)")
    tpose_start_share: float = const("share of resets in the evaluation's T-pose start (issue 24; chosen)")
    reference_noise_m: float = const("uniform +-30 mm on hand pose references (supp.)")
    target_noise_m: float = const("uniform +-2 mm on trajectory targets (supp.)")
    object_pos_noise_m: float = scale("object position noise (not given: chosen)")
    object_yaw_noise_rad: float = scale("object yaw noise (not given: chosen)")
    target_guidance_weight: float = const("weight of L_xi in the actor loss (paper silent: chosen)")
    episode_seconds: float = const("HOI episode time-out; reference motions are <= 4 s (supp. Preprocessing)")
    drop_height_m: float = const("object dropped = 10 cm below its start -> early termination (chosen)")
    train_object: str = scale("'' = every train object of the split (one per block of worlds); a name = only it")
    max_clips: int = scale("train clips per object used (0 = all)")
    batched_frozen_nets: bool = scale("the two frozen priors and the two frozen discriminators in one stacked call "
                                      "each (rl.perf); off = today")
    reward: HOIRewardConfig


@dataclass
class EvalConfig:
    success_hold_seconds: float = const("object not dropped within 0.5 s (supp. Metric details)")
    foot_skate_m_per_frame: float = const("1 cm per frame, horizontal")
    contact_m: float = const("5 mm")
    ttr_radius_m: float = const("12 cm")
    ttr_seconds: float = const("within 0.2 s")
    voxel_pitch_m: float = const("IV voxel pitch (GraspTTA lineage)")
    smoothing_sigma_frames: float = const("Gaussian smoothing of the output (not given: chosen)")
    max_test_clips: int = scale("0 = all")
    fs_reference_fps: float = const("frame rate at which '1 cm per frame' holds (GOAL's 30 fps)")
    ground_z_m: float = const("floor height (GRAB: z-up, floor at 0)")
    success_support_tol_m: float = const("object counts as resting on table/ground within this gap (chosen)")
    interpenetration_frames: int = const("IV/ID frames per phase (supp. Metric details)")
    winding_threshold: float = const("generalised winding number above which a point is inside")
    ttr_mode: str = const("'sequential' (next target after reach or timeout, Sec. 5.2) or 'timed'")
    hand_joint_ids: list = const("SMPL-X joints whose LBS region is the right hand")
    baselines_dir: str = scale("folder of GOAL/IMoS outputs (docs/baselines.md)")
    baselines: list = const("[name, phase it covers, test split] per kinematic baseline (Sec. 5.3)")
    paper_reported: str = const("the paper's printed numbers")
    geometry_backend: str = scale("inside tests/distances: 'warp' (BVH, fast) or 'numpy' (reference)")
    hold_table_xy_m: list = const("kinematic success test: the table moved this far away ('without a table')")
    hold_close_offset_rad: float = const("kinematic success test: finger PD targets closed this far beyond the pose "
                                         "(0 = the paper's protocol; > 0 is not, and the row says so)")
    hold_grasp_frame: str = const("kinematic success test, approaching: 'boundary' (the grasp frame the phase "
                                  "ends with, first contact) or 'reference' (the clip's best hand reference)")
    hold_diagnostic_close_offset_rad: float = const("ground-truth diagnostic only (never a Tab. 1 row): the holds "
                                                    "repeated with finger targets closed this far (0 = skip)")
    replay_max_clips: int = scale("ground truth, replayed (a diagnostic): the first N clips of each test split "
                                  "(0 = all)")
    nconmax: int = scale("contacts per world in the evaluation scenes (holds, replays, rollouts): sized for a "
                         "humanoid lying on the floor (measured peak, docs/evaluation.md)")


@dataclass
class ReportConfig:
    video_clips: int = scale("rollouts per test split drawn in reports/<p>/videos/<split>.gif")
    video_frame_stride: int = const("policy frames per GIF frame")
    video_fps: int = const("GIF frames per second")
    video_dpi: int = const("GIF resolution (file size)")
    video_object_points: int = const("object mesh vertices drawn per frame")
    video_max_bytes: int = const("largest GIF the report stage accepts")


@dataclass
class VariantConfig:
    name: str = const("the variant's name = its file configs/ablations/<name>.yaml (set by the loader)")
    decoupling: bool = const("Tab. 3: separate body and hand priors (else one full-body prior)")
    two_stage: bool = const("Tab. 3: stage 1 with the object fixed, then stage 2 with it free (else stage 2 only)")
    target_guidance: bool = const("Tab. 3: the target-guidance loss L_xi (Sec. 4.2)")


@dataclass
class PriorEvalConfig:
    """Skill evaluation of the frozen priors (stage evaluate_priors, issue 13)."""
    num_envs: int = scale("worlds per evaluation (each a random latent z)")
    body_seconds: float = scale("body: rollout length per world (episodes of prior_env.episode_seconds restart inside)")
    seed_offset: int = const("held-out seed = run.seed + this (targets, latents: not the training draws)")
    heldout_split: str = const("hand: held-out reference clips (style) and probe objects/poses")
    target_hold_s: float = const("body: each held-out random target is held this long; its error is read at the end")
    within_m: list = const("body: fractions of targets reached within these distances (m)")
    style_steps: int = scale("hand: rollout steps whose (s, s') pairs the discriminator scores")
    grasp_seconds: float = const("hand grasp probe: rollout length from the open hand next to the object")
    grasp_min_contacts: int = const("hand grasp probe: a latent closes on the object with >= this many "
                                    "finger-object contacts")


@dataclass
class RenderConfig:
    clips: int = scale("rollouts per test split rendered and exported by render_rollouts (0 = all evaluated)")
    view_width: int = const("pixels per view (two views a row: hand-and-object, hand close-up)")
    view_height: int = const("pixels per view")
    closeup_m: float = const("distance of the close-up camera from the hand centroid (m)")
    mp4_crf: int = const("H.264 constant rate factor of the MP4s (higher: smaller files)")
    gif_stride: int = const("policy frames per GIF frame")
    gif_scale: float = const("GIF size relative to one view (the GIF shows the hand-and-object views of "
                             "rollout and ground truth side by side)")
    gif_colors: int = const("GIF palette size (one palette for all frames)")
    max_bytes: int = const("largest total size of one split's renders (MP4 + GIF + PNG) the stage accepts")
    force_scale_m_per_n: float = const("arrow length per newton of contact force in the rerun recordings")


@dataclass
class Config:
    profile: str = scale("name of the scale profile")
    run: RunConfig
    data: DataConfig
    preprocess: PreprocessConfig
    humanoid: HumanoidConfig
    sim: SimConfig
    objects: ObjectsConfig
    hand_prior: PriorConfig
    body_prior: PriorConfig
    fullbody_prior: PriorConfig
    body_prior_reward: BodyPriorRewardConfig
    hand_prior_reward: HandPriorRewardConfig
    prior_env: PriorEnvConfig
    hoi: HOIConfig
    eval: EvalConfig
    report: ReportConfig
    prior_eval: PriorEvalConfig
    variant: VariantConfig
    render: RenderConfig
