# GENERATED from src/fullbody_grasp/pipeline/registry.py by `fbg dvc-gen`; do not edit.
# tests/pipeline/test_pipeline.py fails when this file is stale.
stages:
  prepare_body_model:
    cmd: python stages/prepare_body_model.py --profile smoke
    deps:
    - stages/prepare_body_model.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/bodymodel
    params:
    - configs/base.yaml:
      - data
      - run
    outs:
    - results/smoke/body_model:
        cache: true
    plots:
    - reports/smoke/figures/body_model.png:
        cache: false
  prepare_dataset:
    cmd: python stages/prepare_dataset.py --profile smoke
    deps:
    - stages/prepare_dataset.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/data
    - src/fullbody_grasp/humanoid
    - src/fullbody_grasp/objects
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/eval/hold.py
    - src/fullbody_grasp/eval/grasp_check.py
    - results/smoke/body_model
    params:
    - configs/base.yaml:
      - data
      - run
      - humanoid
      - objects
      - sim
      - eval
      - preprocess
    outs:
    - results/smoke/dataset:
        cache: true
  preprocess:
    cmd: python stages/preprocess.py --profile smoke
    deps:
    - stages/preprocess.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/data
    - results/smoke/body_model
    - results/smoke/dataset
    params:
    - configs/base.yaml:
      - data
      - preprocess
      - run
    outs:
    - results/smoke/preprocessed:
        cache: true
    metrics:
    - results/smoke/preprocessed_summary.json:
        cache: true
  prepare_objects:
    cmd: python stages/prepare_objects.py --profile smoke
    deps:
    - stages/prepare_objects.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/objects
    - results/smoke/dataset
    params:
    - configs/base.yaml:
      - objects
      - sim
    outs:
    - results/smoke/objects:
        cache: true
  build_humanoid:
    cmd: python stages/build_humanoid.py --profile smoke
    deps:
    - stages/build_humanoid.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/humanoid
    - results/smoke/body_model
    - results/smoke/preprocessed
    params:
    - configs/base.yaml:
      - humanoid
    outs:
    - results/smoke/humanoid:
        cache: true
    plots:
    - reports/smoke/figures/humanoid.png:
        cache: false
  train_hand_prior:
    cmd: python stages/train_hand_prior.py --profile smoke
    deps:
    - stages/train_hand_prior.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    params:
    - configs/base.yaml:
      - hand_prior
      - prior_env
      - sim
      - humanoid
      - run
    outs:
    - results/smoke/priors/hand:
        cache: true
    plots:
    - reports/smoke/figures/train_hand_prior.png:
        cache: false
  train_body_prior:
    cmd: python stages/train_body_prior.py --profile smoke
    deps:
    - stages/train_body_prior.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    params:
    - configs/base.yaml:
      - body_prior
      - body_prior_reward
      - prior_env
      - sim
      - humanoid
      - run
    outs:
    - results/smoke/priors/body:
        cache: true
    plots:
    - reports/smoke/figures/train_body_prior.png:
        cache: false
  train_fullbody_prior:
    cmd: python stages/train_fullbody_prior.py --profile smoke
    deps:
    - stages/train_fullbody_prior.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    params:
    - configs/base.yaml:
      - fullbody_prior
      - body_prior_reward
      - prior_env
      - sim
      - humanoid
      - run
    outs:
    - results/smoke/priors/fullbody:
        cache: true
    plots:
    - reports/smoke/figures/train_fullbody_prior.png:
        cache: false
  train_hoi_stage1__none:
    cmd: python stages/train_hoi_stage1.py --profile smoke --variant none
    deps:
    - stages/train_hoi_stage1.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    - results/smoke/body_model
    - configs/ablations/none.yaml
    - results/smoke/priors/fullbody
    params:
    - configs/base.yaml:
      - hoi
      - prior_env
      - sim
      - humanoid
      - run
      - variant
      - eval
    outs:
    - results/smoke/hoi/none/stage1:
        cache: true
    plots:
    - reports/smoke/figures/train_hoi_stage1_none.png:
        cache: false
  train_hoi_stage1__decoupling:
    cmd: python stages/train_hoi_stage1.py --profile smoke --variant decoupling
    deps:
    - stages/train_hoi_stage1.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    - results/smoke/body_model
    - configs/ablations/decoupling.yaml
    - results/smoke/priors/body
    - results/smoke/priors/hand
    params:
    - configs/base.yaml:
      - hoi
      - prior_env
      - sim
      - humanoid
      - run
      - variant
      - eval
    outs:
    - results/smoke/hoi/decoupling/stage1:
        cache: true
    plots:
    - reports/smoke/figures/train_hoi_stage1_decoupling.png:
        cache: false
  train_hoi_stage1__no_tguid:
    cmd: python stages/train_hoi_stage1.py --profile smoke --variant no_tguid
    deps:
    - stages/train_hoi_stage1.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    - results/smoke/body_model
    - configs/ablations/no_tguid.yaml
    - results/smoke/priors/body
    - results/smoke/priors/hand
    params:
    - configs/base.yaml:
      - hoi
      - prior_env
      - sim
      - humanoid
      - run
      - variant
      - eval
    outs:
    - results/smoke/hoi/no_tguid/stage1:
        cache: true
    plots:
    - reports/smoke/figures/train_hoi_stage1_no_tguid.png:
        cache: false
  train_hoi_stage1__full:
    cmd: python stages/train_hoi_stage1.py --profile smoke --variant full
    deps:
    - stages/train_hoi_stage1.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    - results/smoke/body_model
    - configs/ablations/full.yaml
    - results/smoke/priors/body
    - results/smoke/priors/hand
    params:
    - configs/base.yaml:
      - hoi
      - prior_env
      - sim
      - humanoid
      - run
      - variant
      - eval
    outs:
    - results/smoke/hoi/full/stage1:
        cache: true
    plots:
    - reports/smoke/figures/train_hoi_stage1_full.png:
        cache: false
  train_hoi_stage2__none:
    cmd: python stages/train_hoi_stage2.py --profile smoke --variant none
    deps:
    - stages/train_hoi_stage2.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    - results/smoke/body_model
    - results/smoke/hoi/none/stage1
    - configs/ablations/none.yaml
    - results/smoke/priors/fullbody
    params:
    - configs/base.yaml:
      - hoi
      - prior_env
      - sim
      - humanoid
      - run
      - variant
      - eval
    outs:
    - results/smoke/hoi/none/stage2:
        cache: true
    plots:
    - reports/smoke/figures/train_hoi_stage2_none.png:
        cache: false
  train_hoi_stage2__decoupling:
    cmd: python stages/train_hoi_stage2.py --profile smoke --variant decoupling
    deps:
    - stages/train_hoi_stage2.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    - results/smoke/body_model
    - results/smoke/hoi/decoupling/stage1
    - configs/ablations/decoupling.yaml
    - results/smoke/priors/body
    - results/smoke/priors/hand
    params:
    - configs/base.yaml:
      - hoi
      - prior_env
      - sim
      - humanoid
      - run
      - variant
      - eval
    outs:
    - results/smoke/hoi/decoupling/stage2:
        cache: true
    plots:
    - reports/smoke/figures/train_hoi_stage2_decoupling.png:
        cache: false
  train_hoi_stage2__no_tguid:
    cmd: python stages/train_hoi_stage2.py --profile smoke --variant no_tguid
    deps:
    - stages/train_hoi_stage2.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    - results/smoke/body_model
    - results/smoke/hoi/no_tguid/stage1
    - configs/ablations/no_tguid.yaml
    - results/smoke/priors/body
    - results/smoke/priors/hand
    params:
    - configs/base.yaml:
      - hoi
      - prior_env
      - sim
      - humanoid
      - run
      - variant
      - eval
    outs:
    - results/smoke/hoi/no_tguid/stage2:
        cache: true
    plots:
    - reports/smoke/figures/train_hoi_stage2_no_tguid.png:
        cache: false
  train_hoi_stage2__full:
    cmd: python stages/train_hoi_stage2.py --profile smoke --variant full
    deps:
    - stages/train_hoi_stage2.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    - results/smoke/body_model
    - results/smoke/hoi/full/stage1
    - configs/ablations/full.yaml
    - results/smoke/priors/body
    - results/smoke/priors/hand
    params:
    - configs/base.yaml:
      - hoi
      - prior_env
      - sim
      - humanoid
      - run
      - variant
      - eval
    outs:
    - results/smoke/hoi/full/stage2:
        cache: true
    plots:
    - reports/smoke/figures/train_hoi_stage2_full.png:
        cache: false
  evaluate_ground_truth__goal_test:
    cmd: python stages/evaluate_ground_truth.py --profile smoke --split goal_test
    deps:
    - stages/evaluate_ground_truth.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
    outs:
    - results/smoke/eval/ground_truth/goal_test/per_clip.json:
        cache: true
    - results/smoke/eval/ground_truth/goal_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/ground_truth/goal_test/metrics.json:
        cache: true
  evaluate_ground_truth__s10_test:
    cmd: python stages/evaluate_ground_truth.py --profile smoke --split s10_test
    deps:
    - stages/evaluate_ground_truth.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
    outs:
    - results/smoke/eval/ground_truth/s10_test/per_clip.json:
        cache: true
    - results/smoke/eval/ground_truth/s10_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/ground_truth/s10_test/metrics.json:
        cache: true
  evaluate__none__goal_test:
    cmd: python stages/evaluate.py --profile smoke --variant none --split goal_test
    deps:
    - stages/evaluate.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/hoi/none/stage2
    - configs/ablations/none.yaml
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
      - hoi
      - prior_env
      - humanoid
      - variant
    outs:
    - results/smoke/eval/none/goal_test/per_clip.json:
        cache: true
    - results/smoke/eval/none/goal_test/rollouts.npz:
        cache: true
    - results/smoke/eval/none/goal_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/none/goal_test/metrics.json:
        cache: true
  evaluate__none__s10_test:
    cmd: python stages/evaluate.py --profile smoke --variant none --split s10_test
    deps:
    - stages/evaluate.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/hoi/none/stage2
    - configs/ablations/none.yaml
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
      - hoi
      - prior_env
      - humanoid
      - variant
    outs:
    - results/smoke/eval/none/s10_test/per_clip.json:
        cache: true
    - results/smoke/eval/none/s10_test/rollouts.npz:
        cache: true
    - results/smoke/eval/none/s10_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/none/s10_test/metrics.json:
        cache: true
  evaluate__decoupling__goal_test:
    cmd: python stages/evaluate.py --profile smoke --variant decoupling --split goal_test
    deps:
    - stages/evaluate.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/hoi/decoupling/stage2
    - configs/ablations/decoupling.yaml
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
      - hoi
      - prior_env
      - humanoid
      - variant
    outs:
    - results/smoke/eval/decoupling/goal_test/per_clip.json:
        cache: true
    - results/smoke/eval/decoupling/goal_test/rollouts.npz:
        cache: true
    - results/smoke/eval/decoupling/goal_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/decoupling/goal_test/metrics.json:
        cache: true
  evaluate__decoupling__s10_test:
    cmd: python stages/evaluate.py --profile smoke --variant decoupling --split s10_test
    deps:
    - stages/evaluate.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/hoi/decoupling/stage2
    - configs/ablations/decoupling.yaml
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
      - hoi
      - prior_env
      - humanoid
      - variant
    outs:
    - results/smoke/eval/decoupling/s10_test/per_clip.json:
        cache: true
    - results/smoke/eval/decoupling/s10_test/rollouts.npz:
        cache: true
    - results/smoke/eval/decoupling/s10_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/decoupling/s10_test/metrics.json:
        cache: true
  evaluate__no_tguid__goal_test:
    cmd: python stages/evaluate.py --profile smoke --variant no_tguid --split goal_test
    deps:
    - stages/evaluate.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/hoi/no_tguid/stage2
    - configs/ablations/no_tguid.yaml
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
      - hoi
      - prior_env
      - humanoid
      - variant
    outs:
    - results/smoke/eval/no_tguid/goal_test/per_clip.json:
        cache: true
    - results/smoke/eval/no_tguid/goal_test/rollouts.npz:
        cache: true
    - results/smoke/eval/no_tguid/goal_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/no_tguid/goal_test/metrics.json:
        cache: true
  evaluate__no_tguid__s10_test:
    cmd: python stages/evaluate.py --profile smoke --variant no_tguid --split s10_test
    deps:
    - stages/evaluate.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/hoi/no_tguid/stage2
    - configs/ablations/no_tguid.yaml
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
      - hoi
      - prior_env
      - humanoid
      - variant
    outs:
    - results/smoke/eval/no_tguid/s10_test/per_clip.json:
        cache: true
    - results/smoke/eval/no_tguid/s10_test/rollouts.npz:
        cache: true
    - results/smoke/eval/no_tguid/s10_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/no_tguid/s10_test/metrics.json:
        cache: true
  evaluate__full__goal_test:
    cmd: python stages/evaluate.py --profile smoke --variant full --split goal_test
    deps:
    - stages/evaluate.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/hoi/full/stage2
    - configs/ablations/full.yaml
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
      - hoi
      - prior_env
      - humanoid
      - variant
    outs:
    - results/smoke/eval/full/goal_test/per_clip.json:
        cache: true
    - results/smoke/eval/full/goal_test/rollouts.npz:
        cache: true
    - results/smoke/eval/full/goal_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/full/goal_test/metrics.json:
        cache: true
  evaluate__full__s10_test:
    cmd: python stages/evaluate.py --profile smoke --variant full --split s10_test
    deps:
    - stages/evaluate.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/hoi/full/stage2
    - configs/ablations/full.yaml
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
      - hoi
      - prior_env
      - humanoid
      - variant
    outs:
    - results/smoke/eval/full/s10_test/per_clip.json:
        cache: true
    - results/smoke/eval/full/s10_test/rollouts.npz:
        cache: true
    - results/smoke/eval/full/s10_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/full/s10_test/metrics.json:
        cache: true
  evaluate_baselines__goal_test:
    cmd: python stages/evaluate_baselines.py --profile smoke --split goal_test
    deps:
    - stages/evaluate_baselines.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
    outs:
    - results/smoke/eval/baselines/goal/goal_test/per_clip.json:
        cache: true
    - results/smoke/eval/baselines/goal/goal_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/baselines/goal/goal_test/metrics.json:
        cache: true
  evaluate_baselines__s10_test:
    cmd: python stages/evaluate_baselines.py --profile smoke --split s10_test
    deps:
    - stages/evaluate_baselines.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval
    - src/fullbody_grasp/sim
    - src/fullbody_grasp/humanoid
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/humanoid
    - results/smoke/objects
    params:
    - configs/base.yaml:
      - eval
      - sim
      - run
    outs:
    - results/smoke/eval/baselines/imos/s10_test/per_clip.json:
        cache: true
    - results/smoke/eval/baselines/imos/s10_test/provenance.json:
        cache: true
    metrics:
    - results/smoke/eval/baselines/imos/s10_test/metrics.json:
        cache: true
  evaluate_priors:
    cmd: python stages/evaluate_priors.py --profile smoke
    deps:
    - stages/evaluate_priors.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/eval/priors.py
    - src/fullbody_grasp/pipeline/training.py
    - src/fullbody_grasp/compose
    - src/fullbody_grasp/tasks
    - src/fullbody_grasp/rl
    - src/fullbody_grasp/sim
    - results/smoke/humanoid
    - results/smoke/objects
    - results/smoke/preprocessed
    - results/smoke/priors/body
    - results/smoke/priors/hand
    params:
    - configs/base.yaml:
      - prior_eval
      - prior_env
      - body_prior
      - hand_prior
      - body_prior_reward
      - sim
      - humanoid
      - hoi
      - run
    outs:
    - reports/smoke/priors/provenance.json:
        cache: false
    metrics:
    - reports/smoke/priors/metrics.json:
        cache: false
    plots:
    - reports/smoke/priors/skill.png:
        cache: false
  make_tables:
    cmd: python stages/make_tables.py --profile smoke
    deps:
    - stages/make_tables.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/report
    - src/fullbody_grasp/eval/results.py
    - configs/paper_reported.yaml
    - configs/profiles/paper.yaml
    - results/smoke/eval/ground_truth/goal_test/metrics.json
    - results/smoke/eval/ground_truth/s10_test/metrics.json
    - results/smoke/eval/baselines/goal/goal_test/metrics.json
    - results/smoke/eval/baselines/imos/s10_test/metrics.json
    - results/smoke/eval/none/goal_test/metrics.json
    - results/smoke/eval/none/s10_test/metrics.json
    - results/smoke/eval/decoupling/goal_test/metrics.json
    - results/smoke/eval/decoupling/s10_test/metrics.json
    - results/smoke/eval/no_tguid/goal_test/metrics.json
    - results/smoke/eval/no_tguid/s10_test/metrics.json
    - results/smoke/eval/full/goal_test/metrics.json
    - results/smoke/eval/full/s10_test/metrics.json
    - results/smoke/priors/hand
    - results/smoke/priors/body
    - results/smoke/priors/fullbody
    - results/smoke/hoi/none/stage1
    - results/smoke/hoi/decoupling/stage1
    - results/smoke/hoi/no_tguid/stage1
    - results/smoke/hoi/full/stage1
    - results/smoke/hoi/none/stage2
    - results/smoke/hoi/decoupling/stage2
    - results/smoke/hoi/no_tguid/stage2
    - results/smoke/hoi/full/stage2
    params:
    - configs/base.yaml:
      - eval
    outs:
    - paper_tables/smoke:
        cache: false
  make_report:
    cmd: python stages/make_report.py --profile smoke
    deps:
    - stages/make_report.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/report
    - src/fullbody_grasp/eval/results.py
    - src/fullbody_grasp/eval/rollout.py
    - configs/paper_reported.yaml
    - results/smoke/preprocessed
    - results/smoke/objects
    - results/smoke/eval/ground_truth/goal_test/metrics.json
    - results/smoke/eval/ground_truth/s10_test/metrics.json
    - results/smoke/eval/baselines/goal/goal_test/metrics.json
    - results/smoke/eval/baselines/imos/s10_test/metrics.json
    - results/smoke/eval/none/goal_test/metrics.json
    - results/smoke/eval/none/s10_test/metrics.json
    - results/smoke/eval/decoupling/goal_test/metrics.json
    - results/smoke/eval/decoupling/s10_test/metrics.json
    - results/smoke/eval/no_tguid/goal_test/metrics.json
    - results/smoke/eval/no_tguid/s10_test/metrics.json
    - results/smoke/eval/full/goal_test/metrics.json
    - results/smoke/eval/full/s10_test/metrics.json
    - results/smoke/eval/full/goal_test/rollouts.npz
    - results/smoke/eval/full/s10_test/rollouts.npz
    - reports/smoke/figures/train_hand_prior.png
    - reports/smoke/figures/train_body_prior.png
    - reports/smoke/figures/train_fullbody_prior.png
    - reports/smoke/figures/train_hoi_stage1_none.png
    - reports/smoke/figures/train_hoi_stage1_decoupling.png
    - reports/smoke/figures/train_hoi_stage1_no_tguid.png
    - reports/smoke/figures/train_hoi_stage1_full.png
    - reports/smoke/figures/train_hoi_stage2_none.png
    - reports/smoke/figures/train_hoi_stage2_decoupling.png
    - reports/smoke/figures/train_hoi_stage2_no_tguid.png
    - reports/smoke/figures/train_hoi_stage2_full.png
    - reports/smoke/priors/metrics.json
    - reports/smoke/priors/skill.png
    - configs/profiles/paper.yaml
    - results/smoke/priors/hand
    - results/smoke/priors/body
    - results/smoke/priors/fullbody
    - results/smoke/hoi/none/stage1
    - results/smoke/hoi/decoupling/stage1
    - results/smoke/hoi/no_tguid/stage1
    - results/smoke/hoi/full/stage1
    - results/smoke/hoi/none/stage2
    - results/smoke/hoi/decoupling/stage2
    - results/smoke/hoi/no_tguid/stage2
    - results/smoke/hoi/full/stage2
    - reports/smoke/renders/goal_test
    - reports/smoke/renders/s10_test
    params:
    - configs/base.yaml:
      - eval
      - report
      - sim
    outs:
    - reports/smoke/report.md:
        cache: false
    - reports/smoke/videos:
        cache: false
    plots:
    - reports/smoke/figures/eval/per_object.png:
        cache: false
    - reports/smoke/figures/eval/metrics_vs_paper.png:
        cache: false
  render_rollouts__goal_test:
    cmd: python stages/render_rollouts.py --profile smoke --split goal_test
    deps:
    - stages/render_rollouts.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/report
    - src/fullbody_grasp/bodymodel
    - src/fullbody_grasp/eval/hand.py
    - src/fullbody_grasp/eval/sequence.py
    - src/fullbody_grasp/eval/ground_truth.py
    - results/smoke/eval/full/goal_test/rollouts.npz
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/objects
    params:
    - configs/base.yaml:
      - render
      - eval
      - sim
    outs:
    - reports/smoke/renders/goal_test:
        cache: false
    - results/smoke/exports/full/goal_test:
        cache: true
  render_rollouts__s10_test:
    cmd: python stages/render_rollouts.py --profile smoke --split s10_test
    deps:
    - stages/render_rollouts.py
    - configs/base.yaml
    - configs/profiles/smoke.yaml
    - src/fullbody_grasp/config
    - src/fullbody_grasp/report
    - src/fullbody_grasp/bodymodel
    - src/fullbody_grasp/eval/hand.py
    - src/fullbody_grasp/eval/sequence.py
    - src/fullbody_grasp/eval/ground_truth.py
    - results/smoke/eval/full/s10_test/rollouts.npz
    - results/smoke/body_model
    - results/smoke/preprocessed
    - results/smoke/dataset
    - results/smoke/objects
    params:
    - configs/base.yaml:
      - render
      - eval
      - sim
    outs:
    - reports/smoke/renders/s10_test:
        cache: false
    - results/smoke/exports/full/s10_test:
        cache: true
