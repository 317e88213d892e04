# Rerun recordings of evaluation episodes (re-simulated from model.pt).


rule record:
    """A rerun recording of one evaluation episode (re-simulated from model.pt)."""
    input:
        model=model_of,
    output:
        "data/recordings/{experiment}_seed{seed}_ep{k}.rrd",
    log:
        "logs/record/{experiment}_seed{seed}_ep{k}.log",
    benchmark:
        "benchmarks/record/{experiment}_seed{seed}_ep{k}.tsv"
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "python -m paper_repro record --run {input.model} --episodes {wildcards.k} --total {EVAL_EPISODES} "
        "--out-dir data/recordings > {log} 2>&1"
