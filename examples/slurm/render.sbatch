#!/usr/bin/env bash
# A Caustica render split over a Slurm array job, merged by a dependent job.
#
#   sbatch examples/slurm/render.sbatch SCENE OUTDIR [caustica flags...]
#   sbatch --array=0-15 examples/slurm/render.sbatch scene.pbrt out --iterations 1024
#
# Every array task renders the iterations of its shard (--shard auto reads
# SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT) under the global radius schedule and saves
# its state to OUTDIR/part-K.exr; task 0 also queues the merge job, which waits for the whole
# array (afterok) and writes OUTDIR/image.exr: bit for bit the image one process would make.
# Set CAUSTICA to the binary if it is not on PATH. A failed shard can be re-run alone
# (sbatch --array=K ...); an interrupted one resumes from its part with --resume.
#SBATCH --job-name=caustica
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --output=caustica-%A_%a.log
set -euo pipefail
scene=${1:?usage: render.sbatch SCENE OUTDIR [caustica flags...]}
out=${2:?usage: render.sbatch SCENE OUTDIR [caustica flags...]}
shift 2
caustica=${CAUSTICA:-caustica}
mkdir -p "$out"
k=$(( SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0} ))
if [ "$k" = 0 ]; then
    sbatch --job-name=caustica-merge --dependency="afterok:${SLURM_ARRAY_JOB_ID}" \
        --output="caustica-${SLURM_ARRAY_JOB_ID}-merge.log" \
        --wrap="'$caustica' merge '$out'/part-*.exr --outfile '$out/image.exr'"
fi
"$caustica" "$scene" --quiet --radius-schedule global --shard auto \
    --nthreads "${SLURM_CPUS_PER_TASK:-1}" \
    --checkpoint "$out/part-$k.exr" --outfile "$out/shard-$k.exr" "$@"
