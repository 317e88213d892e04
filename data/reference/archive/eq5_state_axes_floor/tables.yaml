# What the earlier default's tables held: the workflow section of its config at commit f0c4d4d
# (its config file on config/extensions.yaml; data/reference/archive/README.md), in today's form (paper_repro.workflow_tables).
workflow:
  tables:
    table3: [single_none, single_region]
    table3_beyond: []
    table3_as_written: [single_none_paper_as_written, single_region_paper_as_written]
    table4: [multi_iql, multi_dqn, multi_region, multi_reuse, multi_region_reuse]
    remedies: [multi_region_reuse_margin]  # the remedy its run chose
    table4_as_written: [multi_iql_paper_as_written, multi_dqn_paper_as_written, multi_region_paper_as_written,
                        multi_reuse_paper_as_written, multi_region_reuse_paper_as_written]
    table5: multi_region_reuse
