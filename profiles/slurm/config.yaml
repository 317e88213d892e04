# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, pinned in environment.txt):
#   snakemake --profile profiles/slurm
# Every rule declares threads, mem_mb and runtime (minutes); set your account and partition below.
executor: slurm
jobs: 50
latency-wait: 60
retries: 1
rerun-incomplete: true
default-resources:
  slurm_account: "your_account"
  slurm_partition: "cpu"
  mem_mb: 2000
  runtime: 60
