# Training runs (Algorithms 1 and 2, IQL): one job per experiment and seed.


rule train:
    """One experiment, one seed (Algorithms 1 and 2, IQL); resumes from its checkpoint when rerun.
    model.pt is its only declared output: Snakemake deletes a job's outputs before it runs it again, and
    the episodes.csv / evals.csv written so far must stay for the resume. A training that is ready runs
    before every ready evaluation or recording (TRAIN_PRIORITY): the longest chain is trainings."""
    input:
        unpack(train_inputs),
    output:
        model=f"{trained_run_dir('{experiment}', '{seed}')}/model.pt",
    params:
        out=out_dir_of,
        reuse=reuse_argument,
    log:
        "logs/train/{experiment}_seed{seed}.log",
    benchmark:
        "benchmarks/train/{experiment}_seed{seed}.tsv"
    threads: THREADS
    priority: TRAIN_PRIORITY
    resources:
        mem_mb=train_mem_mb,
        runtime=train_runtime,
    shell:
        "python -m paper_repro train --config {CONFIG_FILE} --experiment {wildcards.experiment} "
        "--seed {wildcards.seed} --out {params.out} --threads {threads} --quiet {params.reuse} > {log} 2>&1"
