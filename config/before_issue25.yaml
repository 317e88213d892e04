# The calibrated default before issue 25 (docs/findings.md, "One robot that does not get stuck"): eq. 5's
# state, eq. 7's wall penalty replacing the distance terms, MuJoCo's per-axis floor friction and a 64 x 64
# Q_single trained for Table 2's M = 2000. Its workflow run is committed in data/reference/before_issue25
# (docs/results.md); `snakemake --cores 2 --configfile config/before_issue25.yaml --config source=reference`
# rebuilds its tables, and `train --config config/before_issue25.yaml` any run stored before issue 25.
base: extensions.yaml
defaults:
  state: paper
  wall_penalty: replace
  floor_friction: axes
experiments:
  single_none:
    episodes: 2000
    hidden: [64, 64]
workflow:
  config_file: config/before_issue25.yaml
  reference_dir: data/reference/before_issue25
  table3_beyond: []
  table4_remedies: [multi_region_reuse_margin]  # the remedy its run chose
