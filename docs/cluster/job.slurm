#!/bin/bash
# A sph_slepc case on a cluster: the plan and the model's prediction for the job's ranks first
# (seconds, on the login node or in the job), then the run.  docs/cluster.md explains each step.
#SBATCH --job-name=sph-slepc
#SBATCH --nodes=16
#SBATCH --ntasks-per-node=64
#SBATCH --cpus-per-task=1
#SBATCH --mem=0                      # all of each node's memory: the plan's GiB a rank × 64 must fit
#SBATCH --time=00:30:00
set -euo pipefail
CASE=${1:-case.yaml}

module load petsc slepc               # or: spack load py-slepc4py py-mpi4py py-h5py
source .venv/bin/activate             # made with --system-site-packages, pip install -e .
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1   # one core a rank

# the plan for this job's ranks: memory a rank, PETSc's indices on P ranks, the predicted stages;
# a plan that does not fit is cheaper to see here than after the queue
python -m sph_slepc "$CASE" --dry-run --ranks "$SLURM_NTASKS"

srun --cpu-bind=cores python -m sph_slepc "$CASE" --progress 60 -log_view :run-$SLURM_JOB_ID.petsc-log
