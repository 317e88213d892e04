#!/bin/bash
# start.sh CLONE LOGDIR [snakemake args...]: one start of the workflow run in the clone CLONE, one line in
# LOGDIR/sessions.log at its start and one at its end (the output goes to LOGDIR/snakemake.log)
CLONE=$1; LOGDIR=$(realpath "$2"); shift 2
cd "$CLONE"
echo "$(date -u +%FT%T) start $(git rev-parse --short HEAD) $*" >> "$LOGDIR/sessions.log"
snakemake --rerun-incomplete "$@" >> "$LOGDIR/snakemake.log" 2>&1
echo "$(date -u +%FT%T) end rc=$?" >> "$LOGDIR/sessions.log"
