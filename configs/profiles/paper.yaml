# paper: the paper's scale (Sec. 5.1). Needs GRAB + SMPL-X (set data.grab_root / data.smplx_model_dir) and GPUs.
run: {device: cuda}
data: {source: grab}
preprocess: {refine_iterations: 200}
hand_prior: &prior {num_envs: 8192, max_iterations: 40000, ppo: {num_mini_batches: 16, save_interval: 500}}
body_prior: *prior
fullbody_prior: *prior
hoi: {num_envs: 2048, max_iterations: 190000, ppo: {save_interval: 500}}
eval: {max_test_clips: 0}
