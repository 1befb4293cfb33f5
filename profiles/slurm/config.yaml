# Snakemake execution profile for a SLURM cluster (snakemake-executor-plugin-slurm, in the lock).
#   snakemake all --profile profiles/slurm --config profile=paper
# Each rule declares gpu/mem_mb/runtime in the stage registry; GPU stages ask for one GPU via gres.
executor: slurm
jobs: 32
latency-wait: 60
printshellcmds: true
rerun-incomplete: true
default-resources:
  - slurm_partition=gpu      # EDIT: your cluster's partition
  - slurm_account=none       # EDIT: your account
  - mem_mb=16000
  - runtime=120
set-resources:
  # GPU stages: translate the registry's gpu=1 token into a GRES request
  train_hand_prior: {gres: "gpu:1", cpus_per_task: 8}
  train_body_prior: {gres: "gpu:1", cpus_per_task: 8}
  train_fullbody_prior: {gres: "gpu:1", cpus_per_task: 8}
