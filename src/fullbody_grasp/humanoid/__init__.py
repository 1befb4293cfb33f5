"""The simulated SMPL-X humanoid (paper supp. "Simulation environment").

``build.build_humanoid(model_file, cfg.humanoid, out_dir, pose_stats)`` turns an SMPL-X model
file into a rigid-body humanoid; the ``build_humanoid`` stage writes it to
``results/<p>/humanoid/``. ``mapping.PoseMapping`` converts SMPL-X parameters to simulator
coordinates and back.

On-disk format (``format_version`` 1; ``sim`` reads it, keep it stable)::

    humanoid.xml      MJCF: nested bodies named after SMPL-X joints, root 'pelvis' with
                      <freejoint name="root">; hinges '<body>_x', '<body>_y', '<body>_z' (axes
                      x, y, z of SMPL-X's canonical frame, applied in that order); one <position>
                      actuator per hinge, named like it, with kp/kv (the PD law) and ctrlrange =
                      the joint range; explicit <inertial> (hull mass/inertia), geoms density 0;
                      <contact><exclude> for body pairs touching at rest (none for the synthetic
                      body); meshes in meshes/ (compiler meshdir).
    meshes/*.stl      convex hulls used as collision geometry (ankles and feet)
    summary.json      bodies (name, smplx_joint, parent, actuated, mass, volume, rest_pos_smplx,
                      com, inertia, shape, geom), joint_names (hinges in qpos/actuator order),
                      dof {body, hand, total, body_joints, hand_joints, welded, dropped}, limits
                      {hinge: [lo, hi]} (rad), limit_source, gains {hinge: {kp, kd, armature}},
                      gain_mode, total_mass, smplx_joint_of_body, root_rest_pos_smplx (neutral rest
                      pelvis), root_xml_pos / root_xml_quat_wxyz (T-pose standing at the origin,
                      z up), rest_contact_excludes, qpos_layout, frame
    provenance.json   data source of the limits ('synthetic' | 'grab') and of the body model

Bodies, joints and actuators are in depth-first order of the tree (left leg, right leg, spine
... head, left arm, right arm, right fingers), the order MuJoCo and Newton give them, so
``joint_names[i]`` is MuJoCo ``qpos[7 + i]`` and ``ctrl[i]``. Newton's ``add_mjcf`` merges each
body's three hinges into one D6 joint (label '<body>_x_<body>_y_<body>_z') with the same axis
order, and its free joint stores the quaternion x y z w (``PoseMapping(..., quat_order='xyzw')``).

DoF: 37 bodies (22 body joints incl. the pelvis + 15 right-hand finger joints; jaw, eyes and
left-hand fingers dropped, their vertices merged into the head and the left wrist). The paper's
105 actuated DoF = 48 "finger" DoF (the right wrist + 15 right finger joints, 16 x 3) + 57 body
DoF (19 joints x 3). Of the 20 non-root body joints besides the right wrist one must go; the
paper does not say which. We weld the left wrist (``humanoid.welded_joints``; its hand has no
fingers and plays no part in right-hand grasping): 19 body joints = hips, knees, ankles, feet,
spine1-3, neck, collars, head, shoulders, elbows. With ``welded_joints: []`` the count is 108.
"""
