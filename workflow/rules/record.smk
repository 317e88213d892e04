# Rerun recordings of evaluation episodes (re-simulated from model.pt); those of the methods Figure 7
# draws are made with it (report.smk: fig7_sample_paths), from the same simulation.


rule record:
    """Rerun recordings of a network's evaluation episodes (record_episodes), all from one re-simulation
    of its evaluation."""
    wildcard_constraints:
        experiment=experiment_pattern([e for e in RECORDED if e not in FIG7_EXPERIMENTS]),
        seed=r"\d+",
    input:
        model=model_of,
    output:
        [recording("{experiment}", "{seed}", k) for k in RECORD_EPISODES],
    params:
        episodes=episode_list(RECORD_EPISODES),
    log:
        "logs/record/{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/record/{experiment}_seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "python -m paper_repro record --run {input.model} --episodes {params.episodes} "
        "--threads {threads} --total {EVAL_EPISODES} --out-dir data/recordings > {log} 2>&1"
