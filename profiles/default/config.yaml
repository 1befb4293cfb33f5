# Snakemake execution profile (WHERE jobs run), read automatically for the top-level Snakefile.
# Not to be confused with the scale profiles in configs/profiles/ (HOW BIG a run is: --config profile=gpu).
cores: 2
printshellcmds: true
rerun-incomplete: true
keep-going: false
resources:
  - gpu=0          # set gpu=1 (or more) on a GPU workstation so GPU stages may run
default-resources:
  - mem_mb=4000
  - runtime=30
