# Every constant of the method, with where it comes from. "paper" = Braun et al. 3DV 2024
# (main text or supplementary, "supp."); "SPEC d.N" = decision N of the project's SPEC (the
# paper is silent or ambiguous; docs/decisions.md gives the reason). Scale profiles
# (configs/profiles/) may change only the keys marked scale in src/fullbody_grasp/config/schema.py.
profile: smoke

run:
  seed: 0                 # same seed + same CPU run = same numbers
  device: cpu             # scale: cpu | cuda | cuda:N

data:
  source: auto            # auto: GRAB when grab_root is set, else the synthetic stand-in (SPEC d.7)
  grab_root: null         # folder with GRAB's grab/ and tools/ (README "Real data")
  smplx_model_dir: null   # folder with smplx/SMPLX_NEUTRAL.npz (README "Real data")
  framerate: 120          # GRAB capture rate, Hz (GRAB paper)
  goal_test_objects: [mug, camera, binoculars, apple, toothpaste]   # GOAL object test split (paper Sec. 5.1)
  imos_test_subject: s10  # IMoS subject test split (paper Sec. 5.1)
  synthetic:
    n_subjects: 3         # scale; the last synthetic subject is named s10 (plays IMoS's test subject)
    sequences_per_object: 1
    train_objects: [cylinder, cube, torusknot, wineglass, flashlight, stapler]  # stand-ins, not GRAB's
    test_objects: [apple, binoculars, camera, mug, toothpaste]                  # stand-ins for GOAL's
    max_objects_per_subject: 0   # 0 = all objects for every subject
    seq_seconds: 6.0
    # --- the kinematic generator (all chosen: a plausible stand-in, not from the paper) ---
    workers: 1                    # scale; processes generating sequences and running the grasp check, object by object (output independent of it)
    test_subject_sequences_per_object: 0  # scale; sequences per object of the last subject (s10: the s10 test split, and with a test object the GOAL test split); 0 = sequences_per_object (issue 23: enough test clips to carry a number, at one subject's cost)
    grasp_check_attempts: 5       # TRAINING candidates only: the grasp, as preprocessing will put it on the neutral body, held in the simulator with the squeeze below before it is kept; redrawn up to 5 times, then dropped (issue 18; 0 = no check). Test sequences are kept as generated (issue 23)
    grasp_check_close_offset_rad: 0.4   # training-data plausibility check only: finger PD targets closed 0.4 rad beyond the pose (0.15 held 1 of 6 synthetic frames, 0.4 held 4; chosen). The evaluation holds the pose itself (eval.hold_close_offset_rad: 0)
    intents: [lift, pass, offhand, use]     # GRAB's motion intents
    betas_std: 0.3                # subject betas ~ N(0, 0.3^2): a real shape difference for the neutral conversion, small enough that a grasp survives it (issue 18: at 1.0 the neutral body's arm carries the hand centimetres off the object once it moves; chosen)
    object_pitch_m: 0.002         # SDF grid pitch of the procedural meshes
    object_max_faces: 3000        # decimation target
    table_size: [0.6, 1.0, 0.05]  # table box x, y, thickness (m)
    object_yaw_range: 0.6         # rad
    object_lateral_range: [-0.25, 0.05]   # object y (m)
    object_inset_range: [0.10, 0.18]      # from the near table edge (m)
    stand_distance_range: [0.22, 0.30]    # final pelvis to table edge (m)
    stand_lateral_range: [0.12, 0.22]     # pelvis y - object y (right-hand grasp)
    heading_range: 0.2            # final heading spread (rad)
    walk_distance_range: [1.0, 2.0]       # start 1-2 m away (issue 3)
    approach_angle_range: 0.6     # rad
    walk_speed: 0.9               # m/s
    turn_seconds: 0.5
    hip_amplitude: 0.35           # rad
    foot_lift_m: 0.05             # m, swing foot lift (foot-space gait with stance phases, issue 18)
    arm_swing: 0.25               # rad
    arm_down_angle: 1.3           # rad from the T-pose
    elbow_rest: 0.25              # rad
    bob_amplitude: 0.02           # m, walking hip height below the straight leg at the longest step
    pelvis_drop: 0.0              # m (the bob lowers the pelvis from its standing height)
    reach_seconds: 1.0
    close_seconds: 0.4
    lift_seconds: 0.8
    lift_height_range: [0.10, 0.25]       # m
    move_key_seconds: 0.35
    move_offsets: [[0.0, 0.0, 0.05], [0.25, 0.1, 0.05], [-0.05, 0.25, 0.1], [-0.15, 0.1, 0.3]]   # m, per intent above (lift: hold up, pass: forward, offhand: to the left, use: to the face)
    move_jitter_m: 0.05
    move_twist_range: 0.5         # rad
    top_grasp_below_m: 0.065      # lower objects: top grasp
    side_grasp_azimuth: 0.35      # rad
    grasp_height_fraction: 0.1
    palm_gap_m: 0.0               # palm on the surface (issue 18: a backed-off palm cannot hold)
    pregrasp_offset_m: 0.08
    pregrasp_lift_m: 0.05
    finger_flex: [1.0, 1.2, 0.9]  # rad, segments 1-3
    thumb_flex: [0.5, 0.6, 0.6]   # rad
    thumb_open: [0.6, 0.0, 0.0]   # rad, thumb base turned away from the palm before the hand is placed (issue 22: a straight thumb touched first and never closed)
    closure_steps: 24
    closure_bisections: 4
    touch_m: -0.0005              # a finger stops 0.5 mm into the surface: in contact, no gap (issue 18)
    contact_m: 0.005              # contact labels within 5 mm (supp. Metric details)
    ik_iterations: 150
    ik_lr: 0.05
    ik_pos_scale: 0.002           # m
    ik_rot_scale: 0.05
    ik_mobility:                  # per joint, rest-frame axes x y z (IK preconditioning, chosen)
      - [0.15, 0.02, 0.02]        # spine1: mostly forward flexion
      - [0.15, 0.02, 0.02]        # spine2
      - [0.15, 0.02, 0.02]        # spine3
      - [0.1, 0.1, 0.1]           # right collar
      - [1.0, 1.0, 1.0]           # right shoulder
      - [0.2, 1.0, 0.2]           # right elbow: flexion about y
      - [1.0, 1.0, 1.0]           # right wrist

preprocess:
  target_dt: 0.0666666666666667   # root + wrist targets every 1/15 s from first contact (supp. Preprocessing)
  max_clip_seconds: 4.0           # clips capped at 4 s (supp. Preprocessing)
  reference_window_seconds: 1.0   # window after first contact for the reference frame (supp.; length not given: chosen)
  n_reference_neighbours: 2       # "several references near it" (supp.; count not given: chosen)
  reference_neighbour_stride: 4   # frames at 120 Hz between neighbouring references (chosen)
  reference_frame_step: 4         # the reference frame is searched every 4th frame from first contact: on the 30 Hz policy grid (chosen)
  window_seconds: 4.0             # sliding windows (supp. Preprocessing; = the 4 s cap)
  window_stride_seconds: 0.5      # chosen
  contact_threshold_m: 0.005      # 5 mm contact (supp. Metric details)
  refine_iterations: 50           # scale; contact refinement replacing ContactOpt (SPEC d.5)
  refine_lr: 0.03                 # SPEC d.5 (Adam step; tuned on a synthetic grasp: 20 steps halve the penetration)
  refine_pose_weight: 1.0         # SPEC d.5: stay close to the captured pose
  refine_contact_weight: 10.0     # SPEC d.5: pull target contacts within 5 mm
  refine_penetration_weight: 30.0 # SPEC d.5: push penetrating vertices out (3x contact: chosen, see docs/data_format.md)
  refine_surface_points: 2000     # scale; object surface samples for the signed distance (chosen)
  align_joint: 54                 # SMPL-X right_thumb3: object+table shifted by the thumb-joint offset (supp.; which thumb joint: chosen, the distal one)
  test_approach_seconds: 2.0      # a test clip starts 2 s before first contact (chosen; GRAB approaches take ~1-2 s)
  pose_stats_percentiles: [1.0, 99.0]   # robust per-joint angle range for data-driven joint limits (chosen)
  workers: 1                    # scale; processes preprocessing the sequences, one sequence a job (files do not depend on it)

humanoid:
  density: 1000.0          # kg/m^3, hull volume x density (supp. Simulation environment)
  limit_margin_rad: 0.1    # margin on the data's pose range (paper: limits from data; margin chosen)
  kp_body: 500.0           # PD gains not given (SPEC d.3): ProtoMotions-like (NOTES.md)
  kd_body: 50.0
  kp_hand: 20.0
  kd_hand: 2.0
  action_scale_body: 1.0   # k_s, theta_hat = theta_ref + k_s a (paper Sec. 4.1; value not given)
  action_scale_hand: 0.5
  # bodies (paper supp. "Simulation environment"): no jaw, eyes or left-hand fingers (their vertices
  # join the head / left wrist). The paper's 57 body + 48 finger DoF: 48 = right wrist + 15 right
  # finger joints (16 x 3); 57 = 19 of the 20 remaining non-root body joints: we weld the left wrist
  # (its hand has no fingers; the paper does not say which joint it left out: chosen, docs/decisions.md)
  drop_joint_prefixes: [jaw, left_eye, right_eye, left_index, left_middle, left_pinky, left_ring, left_thumb]
  welded_joints: [left_wrist]
  collision_shapes:        # paper supp.: boxes, cylinders, capsules; hulls for ankles and feet (kinds chosen)
    pelvis: box
    spine: box             # spine1..3
    neck: cylinder
    head: box
    collar: capsule
    shoulder: capsule
    elbow: capsule
    wrist: box             # the palm
    hip: capsule
    knee: capsule
    ankle: hull
    foot: hull
    index: capsule
    middle: capsule
    pinky: capsule
    ring: capsule
    thumb: capsule
  # wide anatomical limits (deg; left side, hinges x, y, z; right side mirrored) used only when no
  # preprocessed data is given (the paper takes limits from the data); chosen
  default_limits_deg:
    spine: [[-60, 60], [-60, 60], [-60, 60]]
    neck: [[-60, 60], [-70, 70], [-50, 50]]
    head: [[-60, 60], [-70, 70], [-50, 50]]
    collar: [[-30, 30], [-30, 30], [-30, 30]]
    shoulder: [[-90, 90], [-135, 60], [-100, 90]]   # z < 0 lowers the arm, y < 0 swings it forward
    elbow: [[-90, 90], [-150, 10], [-20, 20]]       # y < 0 bends the elbow
    wrist: [[-90, 90], [-45, 45], [-80, 80]]
    hip: [[-130, 30], [-45, 45], [-30, 60]]         # x < 0 lifts the thigh forward
    knee: [[-10, 150], [-20, 20], [-10, 10]]        # x > 0 bends the knee
    ankle: [[-50, 50], [-30, 30], [-30, 30]]
    foot: [[-45, 45], [-10, 10], [-10, 10]]
    index1: [[-15, 15], [-25, 25], [-100, 20]]      # z < 0 flexes the left fingers (mirrored: z > 0 right)
    middle1: [[-15, 15], [-25, 25], [-100, 20]]
    pinky1: [[-15, 15], [-25, 25], [-100, 20]]
    ring1: [[-15, 15], [-25, 25], [-100, 20]]
    index: [[-15, 15], [-10, 10], [-110, 10]]       # joints 2 and 3
    middle: [[-15, 15], [-10, 10], [-110, 10]]
    pinky: [[-15, 15], [-10, 10], [-110, 10]]
    ring: [[-15, 15], [-10, 10], [-110, 10]]
    thumb: [[-90, 90], [-90, 90], [-90, 90]]
  limit_stat: minmax       # the data's min/max hinge angles (+ margin) over the whole dataset; 'percentile' uses pose_stats' 1/99 %
  limits_include_anatomical: true   # join the data's limits with default_limits_deg: a few clips never clip a human range (issue 18; chosen)
  pd_gain_mode: gravity    # k_p, k_d not given (SPEC d.3): kp = max(I w^2, M g r / pd_sag_rad), kd = 2 zeta sqrt(kp I) (humanoid/gains.py; issue 18: inertia-only gains let the arm sag 8-28 cm)
  pd_sag_rad: 0.005        # rad, static sag of a hinge under its subtree's weight (chosen: the reaching wrist holds within 2 cm, tests/humanoid/test_humanoid_hold.py)
  pd_omega_body: 25.0      # rad/s; natural_frequency rule, and the floor of the gravity rule (chosen)
  pd_omega_hand: 40.0      # rad/s, fingers: kp ~1.6 N m/rad, a 0.1 rad closing offset presses ~4 N at 4 cm, enough for a 0.5 kg pinch at mu = 1 (chosen; 25 gave 0.63)
  pd_zeta: 1.0             # critical damping (chosen)
  armature_body: 0.01      # kg m^2, stabilises light distal joints at 120 Hz (chosen)
  armature_hand: 0.001     # kg m^2, fingers: ~0.65 N m/rad per finger joint at w = 25 (chosen)
  finger_effort_limit: 0.1  # N m, actuator effort limit of every finger hinge (0 = unlimited; issue 24, docs/decisions.md "Finger effort limit")
  rest_contact_margin_m: 0.002   # body pairs touching at rest are excluded from self-collision (chosen)
  rest_contact_poses_deg:        # body pairs touching in these poses are excluded too: with the arms lowered the fitted upper-arm capsules overlap the torso boxes (2 kN self-contact pushed the grasping hand 7 cm; issue 18, chosen)
    - {left_shoulder_z: -75.0, right_shoulder_z: 75.0}

sim:
  sim_hz: 120              # supp. Simulation environment
  policy_hz: 30            # paper Sec. 5.1 (4 physics steps per policy step)
  njmax: 400               # scale; constraint rows per world (NOTES.md)
  njmax_rows_per_contact: 4   # scale; njmax >= this x nconmax + DoF (today's floor; 0 = njmax as given, sized from a measured peak)
  nconmax: 192             # scale; contacts per world (NOTES.md had 100; the bone-aligned primitives needed 104 in broadphase at rest: chosen with headroom)
  table_height: 0.75       # m, used when the data gives no table pose
  object_density: 500.0    # kg/m^3, "constant density" (supp.; value not given: chosen)
  hand_root_body: right_wrist   # MJCF body whose subtree is the right hand (sensing, hand DoF; SMPL-X joint 21)
  table_size: [1.0, 0.8, 0.05]  # m, box extents when the data gives no table mesh (chosen)
  humanoid_table_collision: false   # supp. "Simulation environment": humanoid-table collisions disabled
  hand_prior_self_collision: true   # supp.: finger self-collisions on for the hand prior, off for HOI
  friction: 1.0            # Coulomb mu of table/object (not given: chosen, MuJoCo default)
  armature: 0.0            # minimum armature per actuated DoF (chosen; MJCF may set its own)
  solver_iterations: 20    # MuJoCo Newton solver iterations (chosen: converges well before 20 here)
  ls_iterations: 10        # MuJoCo line-search iterations (chosen)
  tolerance: 1.0e-8        # MuJoCo solver tolerance (MuJoCo default); the solver loop runs until every world converges or hits solver_iterations
  ls_tolerance: 0.01       # MuJoCo line-search tolerance (MuJoCo default)
  body_self_collision: true   # collisions between non-adjacent humanoid body parts (outside the right hand); false = one negative group
  cone: elliptic           # MuJoCo friction cone: elliptic (true Coulomb cone); needed for impratio > 1 (MuJoCo XML reference, option/impratio: high impratio not recommended with pyramidal). Newton default pyramidal let a grasped cylinder creep out of the hand (tests/sim/test_sim_grasp.py)
  impratio: 10.0           # MuJoCo frictional-to-normal impedance ratio (default 1): > 1 makes friction 'harder' and prevents slip without raising mu (MuJoCo XML reference, option/impratio); 10 chosen: at 1 a cylinder held by the PD-closed hand crept 2-5 cm in 2 s, at 10 < 1 cm (tests/sim/test_sim_grasp.py)
  finger_solref: [0.02, 2.0]   # MuJoCo [timeconst s, dampratio] of the right hand's geoms: over-damped (MuJoCo default [0.02, 1]); chosen by the issue-24 sweep, reports/bench/finger_contacts_cpu.json, docs/decisions.md "Finger contacts"
  finger_solimp: [0.995, 0.9995, 0.001, 0.5, 2.0]  # MuJoCo [dmin, dmax, width m, midpoint, power] of the hand's geoms: much harder than MuJoCo's default [0.9, 0.95, ...]: the creep rate goes with 1 - dmin (issue-24 sweep, docs/decisions.md "Finger effort limit")
  finger_solmix: 10.0      # weight of the hand's solref/solimp when mixed with the object's (MuJoCo default 1 = average; 10: the finger's dominate, issue-24 sweep)
  integrator: implicitfast # implicit in the PD damping: stiff PD stable at 120 Hz (NOTES.md)
  enable_multiccd: true    # up to 4 contacts per convex pair (NOTES.md: a single hull rests flat)
  max_hull_vertices: 64    # MuJoCo maxhullvert of object hulls and the humanoid's foot/ankle mesh hulls (newton's default 64; issue 25 sweeps 32)
  contact_margin: 0.0      # m, MuJoCo geom margin of every shape (0 = MJCF/newton default; newton zeroes it whenever box geoms exist under nativeccd/multiccd: a no-op with our box-bone humanoid)
  max_joint_speed: 1000.0  # NaN guard: worlds with |qd| above this are reset (chosen)

objects:                   # supp.: decimated meshes, convex decomposition, mass = volume x density
  target_faces: 2000       # scale; quadric decimation target (paper: "decimate", count not given: chosen)
  coacd_threshold: 0.1     # scale; CoACD concavity threshold (CoACD default 0.05; chosen for speed)
  coacd_max_convex_hull: 16        # scale; hulls per object cap (chosen)
  coacd_preprocess_resolution: 30  # scale; CoACD manifold preprocessing (CoACD default 50)
  coacd_resolution: 1000   # scale; CoACD sampling resolution (CoACD default 2000)
  coacd_mcts_iterations: 60        # scale; CoACD MCTS iterations (CoACD default 150)
  max_hull_vertices: 64    # vertices kept per hull (chosen)
  seed: 0                  # CoACD seed

# Priors (paper Sec. 4.1 and 5.1; ASE defaults where the paper is silent, SPEC d.3)
hand_prior: &prior
  num_envs: 8192           # scale; Sec. 5.1
  max_iterations: 40000    # scale; Sec. 5.1 ("40k epochs")
  ppo:                     # PPO as rsl-rl runs it; keys named as rsl-rl's config keys (rl.train.build_train_cfg)
    num_steps_per_env: 32    # Sec. 5.1
    save_interval: 500       # scale
    learning_rate: 2.0e-5    # Sec. 5.1 (fixed; rsl-rl's adaptive schedule is off)
    schedule: fixed          # Sec. 5.1: a fixed learning rate (rsl-rl's adaptive KL schedule off)
    gamma: 0.99              # Sec. 5.1
    lam: 0.95                # ASE default
    num_learning_epochs: 6   # ASE default
    num_mini_batches: 16     # scale; 8192*32/16 = 16384 samples per minibatch (ASE)
    clip_param: 0.2          # ASE e_clip
    value_loss_coef: 5.0     # ASE critic_coef
    entropy_coef: 0.0        # ASE (rsl-rl default 0.01 is off)
    max_grad_norm: 1.0       # ASE grad_norm (rsl-rl always clips)
    use_clipped_value_loss: false  # ASE clip_value
    actor_hidden_dims: [1024, 1024, 512, 512]   # Sec. 4.1
    critic_hidden_dims: [1024, 1024, 512, 512]  # ASE: critic as large as the actor (paper silent)
    activation: relu         # Sec. 4.3, ReLU after every layer
    obs_normalization: true  # ASE normalize_input
    init_std: 0.0550         # exp(-2.9), constant (paper "constant variance"; value ASE's)
    use_mixed_precision: false   # issue 25 lever (rl.perf): bf16 autocast of the update's forward; off = today
    fused_adam: false        # issue 25 lever (rl.perf): torch.optim.Adam(fused=True); off = today
    defer_loss_reads: false  # issue 25 lever (rl.perf): rsl-rl's per-minibatch loss .item() read once per update; off = today
    tf32_matmul: false       # issue 22 lever (rl.perf): TF32 matmuls on CUDA while training (changes the numbers at ~1e-3); off = today
    init_at_random_ep_len: true   # rsl-rl's learn argument: first episodes start at random steps of the time-out, so resets do not come in lockstep (docs/decisions.md; chosen, paper silent)
  disc_hidden: [1024, 1024, 512]         # Sec. 4.1, shared by discriminator and encoder
  latent_dim: 64           # ASE default (SPEC d.3)
  latent_steps_min: 1      # ASE: resampled every randint(1, 150) steps
  latent_steps_max: 150
  disc_reward_weight: 0.5  # ASE default (SPEC d.3)
  enc_reward_weight: 0.5   # ASE default (SPEC d.3)
  gradient_penalty: 5.0    # ASE default
  logit_reg: 0.01          # ASE default
  disc_weight_decay: 1.0e-4  # ASE default
  disc_coef: 5.0           # ASE default
  enc_coef: 5.0            # ASE default
  diversity_bonus: 0.01    # ASE default
  task_reward_weight: 1.0  # supp. r_b = r_xi^b + r_reg^b - log(1-D) + beta log q: task terms unweighted
  disc_reward_scale: 2.0   # ASE; x disc_reward_weight 0.5 = the paper's unit weight on -log(1-D)
  enc_reward_scale: 1.0    # ASE
  style_eps: 1.0e-4        # -log(max(1 - sigmoid(D), 1e-4)) (ASE)
  diversity_target: 1.0    # ASE amp_diversity_tar
  demo_buffer_size: 200000 # scale; ASE
  replay_buffer_size: 200000  # scale; ASE
  disc_normalize_input: true  # ASE normalises AMP observations
body_prior: *prior
fullbody_prior: *prior     # the no-decoupling ablation (Tab. 3, row 1)

body_prior_reward:         # supp. "Body prior" reward: r = r_xi^b + r_reg^b (tasks/terms.py: one block per term)
  kernel_as_printed: false # SPEC d.8: false = clamp(d - beta, min=0) (reward decays outside the band); true = the printed min(d, beta) - beta (flat outside beta: no gradient)
  terms:                   # term -> {weight, its function's constants}; the supp. prints the plain sum (weights 1.0)
    r_xi:                  # r_xi^b = exp(-alpha_b Delta t_b) + exp(-alpha_h Delta t_h) (supp. Body-Prior Reward)
      weight: 1.0          # supp.: unweighted sum
      beta_b: 0.2          # m, root target band (supp.)
      beta_h: 0.005        # m, wrist target band (supp.)
      alpha_b: 2.0         # supp.
      alpha_h: 3.0         # supp.
    r_reg:                 # r_reg^b = 1 - min(exp(|v_wrist| - 0.8), 10) (supp.; SPEC d.1)
      weight: 1.0          # supp.: unweighted sum
      v_ref: 0.8           # m/s (supp.)
      cap: 10.0            # supp.

hand_prior_reward:         # supp./Eq. 1: the hand prior has no task reward (ASE style + encoder rewards only)
  terms: {}                # term -> {weight, constants} (tasks/terms.py); none in the paper

prior_env:                 # skill-prior environments (tasks/envs)
  episode_seconds: 10.0    # time-out; ASE max_episode_length 300 steps at 30 Hz (chosen: paper silent)
  fall_height_m: 0.5       # fall = root below 0.5 m -> early termination (chosen; ASE uses ground contact of non-foot bodies)
  target_lookahead_s: 0.0666666667   # body-prior targets: the reference root/wrist 1/15 s ahead (supp. Preprocessing target spacing)
  park_position: [50.0, 0.0, 0.0]    # priors have no table/object: both parked here, object pinned (chosen)
  root_body: pelvis        # SMPL-X root joint
  hand_tip_bodies: [right_thumb3, right_index3, right_middle3, right_ring3, right_pinky3]   # supp. A.1 fingertip joints
  body_key_bodies: [left_elbow, right_elbow, left_wrist, right_wrist, left_knee, right_knee, left_ankle, right_ankle, left_foot, right_foot]   # supp. A.1
  min_segment_frames: 3    # a reference segment needs a previous and a next frame for (s, s') pairs
  target_source: random    # body-prior targets: random (supp. "randomly sampled") | reference (lookahead along the clip); docs/decisions.md "Priors"
  target_root_min_m: 0.0   # random root target at U(min, max) m from the root, uniform direction (chosen)
  target_root_max_m: 2.0   # chosen: the approach clips start 1-2 m away (data.synthetic.walk_distance_range, GRAB)
  target_wrist_center_body: right_shoulder   # random wrist target: ball around the shoulder's rest offset from the root target (chosen)
  target_wrist_reach_m: 0.6   # ball radius: arm's reach of the 1.70 m neutral adult (shoulder-wrist ~0.55 m; chosen)
  target_resample_min_s: 1.0  # targets resampled after U(1, 3) s and at every reset (chosen; paper silent)
  target_resample_max_s: 3.0

hoi:                       # hand-object policy (paper Sec. 4.2, 5.1, supp.)
  num_envs: 2048           # scale; Sec. 5.1
  max_iterations: 190000   # scale; Sec. 5.1 ("190k epochs")
  ppo:                     # PPO as rsl-rl runs it; keys named as rsl-rl's config keys (rl.train.build_train_cfg)
    num_steps_per_env: 32    # Sec. 5.1
    save_interval: 500       # scale
    learning_rate: 2.0e-5    # Sec. 5.1
    schedule: fixed          # Sec. 5.1: a fixed learning rate (rsl-rl's adaptive KL schedule off)
    gamma: 0.99              # Sec. 5.1
    lam: 0.95                # GAE lambda (ASE default)
    num_learning_epochs: 6   # ASE default
    num_mini_batches: 4      # scale; 2048*32/4 = 16384 samples per minibatch
    clip_param: 0.2          # ASE e_clip
    value_loss_coef: 5.0     # ASE critic_coef
    entropy_coef: 0.0        # ASE
    max_grad_norm: 1.0       # ASE grad_norm
    use_clipped_value_loss: true   # rsl-rl's default, which the HOI policy always ran with (the priors: false, ASE)
    actor_hidden_dims: [1024, 512, 256]   # "3-layer MLP" (sizes not given: ASE's high-level policy)
    critic_hidden_dims: [1024, 512, 256]  # chosen: as the actor
    activation: relu         # chosen, as the priors (Sec. 4.3)
    obs_normalization: true  # ASE normalize_input
    init_std: 0.1            # constant std (Sec. 4.3 "constant variance"; value chosen)
    use_mixed_precision: false   # issue 25 lever (rl.perf): bf16 autocast of the update's forward; off = today
    fused_adam: false        # issue 25 lever (rl.perf): torch.optim.Adam(fused=True); off = today
    defer_loss_reads: false  # issue 25 lever (rl.perf): rsl-rl's per-minibatch loss .item() read once per update; off = today
    tf32_matmul: false       # issue 22 lever (rl.perf): TF32 matmuls on CUDA while training (changes the numbers at ~1e-3); off = today
    init_at_random_ep_len: true   # rsl-rl's learn argument: first episodes start at random steps of the time-out, so resets do not come in lockstep (docs/decisions.md; chosen, paper silent)
  stage1_fraction: 0.5     # two-stage split (not given: chosen)
  tpose_start_share: 0.25  # share of HOI resets that start as evaluation does (T-pose at the test root, clip frame 0; supp. Metric details; share chosen, docs/decisions.md)
  reference_noise_m: 0.03  # uniform [-30, 30] mm on hand pose references (supp.), one shift of the reference relative to the object
  target_noise_m: 0.002    # uniform [-2, 2] mm on trajectory targets (supp.)
  object_pos_noise_m: 0.05 # scale; rigid scene jitter (object, table, targets) in the horizontal plane; not given: chosen
  object_yaw_noise_rad: 0.5  # scale; not given: chosen
  target_guidance_weight: 1.0  # weight of L_xi = |xi_bar - xi~|^2 (Sec. 4.2; weight not given: chosen)
  episode_seconds: 4.0     # time-out; reference motions are at most 4 s (supp. Preprocessing; chosen)
  drop_height_m: 0.1       # object 10 cm below its start = dropped -> early termination (chosen; paper silent)
  train_object: ""         # scale; '' = every train object of the split (one per block of worlds); a name = that object only
  max_clips: 0             # scale; train clips per object (0 = all)
  batched_frozen_nets: false   # issue 25 lever (rl.perf): both frozen priors / both discriminators in one stacked call each; off = today
  reward:                  # supp. reward function
    w_task: 0.9            # w_T (not given: ASE high-level 0.9, SPEC d.3)
    w_style: 0.1           # w_S (ASE 0.1)
    contact_force_threshold: 0.0  # N; c_h = 1 when the net contact force > 0 (supp.)
    reach_radius: 0.12     # m; wrist within this of a target -> next target (TTR radius, supp. Metric details; chosen)
    eta_far: 0.5           # m; phase state 1/2 boundary (supp. Motion-Phase)
    eta_near: 0.2          # m; phase state 2/3 boundary (supp.)
    eta_rise: 0.03         # m; object raised > 3 cm (supp.)
    eta_states: 6          # six states -> 0.0 .. 1.0 (supp.)
    style_eps: 1.0e-4      # -log(max(1 - sigmoid(D), 1e-4)) (ASE)
    kernel_as_printed: false   # SPEC d.8: false = clamp(d - beta, min=0); true = the printed min(d, beta) - beta (flat outside beta)
    terms:                 # r_T = sum of weight x term (tasks/terms.py); supp. prints the plain sum: every weight 1.0; 0 drops a term (ablations)
      r_x:                 # r_x = 0.5 exp(-1.25 dx_1:J) + exp(-1.5 dx_1:1) (supp. Position Reward)
        weight: 1.0        # supp.: unweighted sum
        beta_x: 0.01       # m (supp.)
        w_all: 0.5         # supp. Position Reward
        alpha_all: 1.25    # supp. Position Reward
        alpha_wrist: 1.5   # supp. Position Reward
      r_theta:             # r_theta = exp(-2.5 dq_h) (supp. Orientation Reward)
        weight: 1.0        # supp.
        beta_theta: 0.1    # rad (supp.)
        alpha: 2.5         # supp. Orientation Reward
      r_c_mask:            # r_c,mask = 1 - exp(-1.6 c_mask) (supp. Contact Reward; r_c = r_c,mask + r_c,force + r_c,tab)
        weight: 1.0        # supp.
        alpha: 1.6         # supp. Contact Reward
      r_c_force:           # r_c,force = exp(0.25 eta_force) I (supp.; per joint, mean over target contacts: chosen)
        weight: 1.0        # supp.
        beta_c: 15.0       # x object mass (supp.)
        alpha: 0.25        # supp. Contact Reward
      r_c_tab:             # r_c,tab = I[f_h > 0] I[f_tab = 0] (supp. Contact Reward; zero = contact_force_threshold)
        weight: 1.0        # supp.
      r_xi:                # r_xi = exp(-1.25 dt_b) + exp(-3 dt_h) + 0.008 N_success (supp. Trajectory Reward)
        weight: 1.0        # supp.
        beta_b: 0.01       # m (supp.)
        beta_h: 0.01       # m (supp.)
        alpha_b: 1.25      # supp.
        alpha_h: 3.0       # supp.
        alpha_s: 0.008     # supp.
      r_reg:               # r_reg = exp(-|t_dot_o|) + exp(-|D^order t_h|) (supp. Regularisation)
        weight: 1.0        # supp.
        order: 2           # supp. prints t_ddot_h (2nd difference) while calling it jerk; 2 = as printed

eval:                      # supp. Metric details
  success_hold_seconds: 0.5
  foot_skate_m_per_frame: 0.01
  contact_m: 0.005
  ttr_radius_m: 0.12
  ttr_seconds: 0.2
  voxel_pitch_m: 0.005     # IV voxel pitch (GraspTTA lineage, NOTES.md)
  smoothing_sigma_frames: 2.0   # Gaussian smoothing (sigma not given: chosen)
  max_test_clips: 0        # scale; 0 = all
  fs_reference_fps: 30.0   # FS "1 cm per frame" at GOAL's 30 fps (supp. cites GOAL); rescaled for other rates
  ground_z_m: 0.0          # GRAB convention: z-up, floor at z = 0
  success_support_tol_m: 0.01   # object resting on table/ground when its lowest point is within 1 cm (chosen)
  interpenetration_frames: 5    # last 5 (approaching) / 5 evenly spaced (manipulation) frames (supp.)
  winding_threshold: 0.5   # inside test = generalised winding number > 0.5 (robust on the open hand mesh)
  ttr_mode: sequential     # Sec. 5.2: a target not reached in time fails, the next one is sampled; 'timed': window after each target's time
  hand_joint_ids: [21, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54]  # right wrist + fingers (MANO-like region by LBS argmax)
  baselines_dir: data/baselines  # scale; GOAL/IMoS outputs, format in docs/baselines.md; absent = "not provided"
  baselines: [[goal, approaching, goal_test], [imos, manipulation, s10_test]]  # [name, phase, split]: Sec. 5.3 / Tab. 1 (GOAL until grasp on the object split, IMoS after grasp on s10)
  paper_reported: configs/paper_reported.yaml                # numbers as printed (copied from shared/paper/reported.yaml)
  geometry_backend: warp   # scale; IV/ID/CR geometry: 'warp' (BVH-accelerated winding numbers, ~30x) or 'numpy' (reference); same quantities
  hold_table_xy_m: [50.0, 0.0]  # PD-hold success of kinematic sequences runs "without a table" (supp.): the table is moved here, out of reach
  hold_close_offset_rad: 0.0    # SPEC d.10: "the PD-controller only maintains the input pose", fingers included; > 0 closes the finger targets that far beyond the pose (not the paper's protocol: a row measured so is labelled)
  hold_grasp_frame: boundary    # SPEC d.10: approaching success holds the grasp frame the phase ends with (first hand-object contact, eval.phases); 'reference' = the clip's best hand reference frame
  hold_diagnostic_close_offset_rad: 0.4   # diagnostic only (metrics.json 'hold_squeezed', tab_gt_diagnostics; never a Tab. 1 row): the GT holds repeated with the finger targets closed 0.4 rad beyond the pose (the issue-18 squeeze), to show what it changes
  replay_max_clips: 0           # scale; "ground truth, replayed" diagnostic on the first N clips of each test split (0 = all; a replay is the clip's whole length in the simulator: ~65 s per object on 2 CPU cores)
  nconmax: 640                  # scale; contacts per world in evaluation scenes: a humanoid lying on the floor: 175 contacts per world measured (scripts/contact_peak.py), 478 in 2 worlds logged before (issue 23); 640 = 2.7x headroom over the latter; pooled over worlds by MuJoCo Warp (docs/evaluation.md "Contact capacity")

report:                    # reports/<p>/report.md (presentation only: no effect on any number)
  video_clips: 3           # scale; rollouts per test split in reports/<p>/videos/<split>.gif
  video_frame_stride: 3    # policy frames (30 Hz) per GIF frame: 10 GIF frames per second of motion
  video_fps: 10            # GIF frame rate: real time with the stride above
  video_dpi: 80            # small files (< 2 MB for 3 clips x 4 s)
  video_object_points: 400 # object mesh vertices drawn per frame
  video_max_bytes: 2000000 # the stage fails when a GIF is larger (lower dpi/clips or raise the stride)

prior_eval:                # skill of the frozen priors (stage evaluate_priors; issue 13; docs/decisions.md "Priors")
  num_envs: 64             # scale; worlds per evaluation, each with its own random latent z
  body_seconds: 20.0       # scale; body rollout per world: 8 held-out targets of 2.5 s (2 episodes of 10 s)
  seed_offset: 1000        # chosen: held-out targets/latents use run.seed + 1000
  heldout_split: goal_test # chosen: hand style references and grasp-probe poses from the unseen-object test split
  target_hold_s: 2.5       # chosen: each held-out random target held 2.5 s, its error read at the end
  within_m: [0.1, 0.2]     # chosen (issue 13): fractions of targets reached within 10 / 20 cm
  style_steps: 60          # scale; 2 s of rollout pairs scored by the hand discriminator
  grasp_seconds: 2.0       # chosen: grasp-probe rollout length
  grasp_min_contacts: 3    # issue 13: a closed grasp = >= 3 finger-object contacts at the end

variant:                   # Tab. 3 row; set by configs/ablations/*.yaml
  name: full
  decoupling: true
  two_stage: true
  target_guidance: true

render:                    # render_rollouts stage: reports/<p>/renders/<split>/, results/<p>/exports/ (presentation only)
  clips: 0                 # scale; rollouts per test split rendered and exported (0 = all evaluated)
  view_width: 384          # pixels per view (multiple of 16 for H.264); a row = hand-and-object view | hand close-up
  view_height: 288
  closeup_m: 0.45          # close-up camera distance from the hand centroid (m)
  mp4_crf: 28              # H.264 quality (higher: smaller); committed smoke renders stay a few MB
  gif_stride: 3            # policy frames (30 Hz) per GIF frame: 10 GIF frames per second
  gif_scale: 1.0           # GIF = the hand-and-object view of rollout and ground truth side by side (2 x 384 = 768 px wide)
  gif_colors: 48           # one palette for all GIF frames
  max_bytes: 3000000       # the stage fails when one split's renders are larger (raise crf/stride, lower size)
  force_scale_m_per_n: 0.01  # rerun recordings: arrow length per newton of hand-object contact force
