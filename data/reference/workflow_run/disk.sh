#!/bin/bash
# disk.sh CLONE LOGDIR: every 30 s, the bytes the workflow run in CLONE holds, into LOGDIR/disk.log
CLONE=$1; LOGDIR=$(realpath "$2")
cd "$CLONE"
while true; do
  echo "$(date -u +%FT%T) $(du -sbc data/runs data/eval data/recordings figures logs benchmarks .snakemake 2>/dev/null | tail -n 1 | cut -f1)" >> "$LOGDIR/disk.log"
  sleep 30
done
