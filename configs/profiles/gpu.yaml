# gpu: one GPU, minutes per stage (each training stage fits a 10-minute call).
run: {device: cuda}
data:
  synthetic: {n_subjects: 10, sequences_per_object: 3, max_objects_per_subject: 0, workers: 14, test_subject_sequences_per_object: 4}   # test splits: 155 goal_test, 44 s10_test clips (issue 23: >= 40)
preprocess: {refine_iterations: 100}
hand_prior: &prior {num_envs: 4096, max_iterations: 300, ppo: {num_mini_batches: 8, save_interval: 50}}
body_prior: *prior
fullbody_prior: *prior
hoi: {num_envs: 4096, max_iterations: 120, ppo: {num_mini_batches: 8, save_interval: 20}}   # 60 iterations per HOI stage, 131k samples each
eval: {max_test_clips: 0}
