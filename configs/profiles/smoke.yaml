# smoke: any CPU, CI. Synthetic data, a few worlds, a few iterations per stage.
run: {device: cpu}
data:
  synthetic: {n_subjects: 3, sequences_per_object: 1, max_objects_per_subject: 4, test_subject_sequences_per_object: 2, workers: 2}   # test splits: 8 goal_test, 8 s10_test clips (issue 23: >= 8); workers: the 2-core CI machine
preprocess: {refine_iterations: 20, refine_surface_points: 1000, workers: 2}   # workers: the 2-core CI machine
hand_prior: &prior {num_envs: 8, max_iterations: 4, ppo: {num_mini_batches: 2, save_interval: 2}}
body_prior: *prior
fullbody_prior: *prior
hoi: {num_envs: 8, max_iterations: 4, ppo: {save_interval: 2}}
eval: {max_test_clips: 2, replay_max_clips: 2}   # policy rollouts and GT replays: the first 2 test clips; GT rows: all
objects: {target_faces: 600, coacd_threshold: 0.3, coacd_max_convex_hull: 4, coacd_preprocess_resolution: 20, coacd_resolution: 500, coacd_mcts_iterations: 20}
prior_eval: {num_envs: 8, body_seconds: 5.0, style_steps: 20}
