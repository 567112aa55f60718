# Studies (config `study`): every point is the whole chain under results/study/<point>/,
# made by the same rules; this rule collects them into one table and one figure per key.

rule study:
    input:
        code=code("study.py"),
        metrics=[STUDY_RUNS[p] + REL["metrics"] for p in POINTS],
        diagnostics=[STUDY_RUNS[p] + REL["diagnostics"] for p in POINTS],
    output:
        table=report(f"{R}/study/sweep.csv", caption="../report/study.rst", category="Study"),
        by_seed=f"{R}/study/table1_by_seed.csv",
        claims=f"{R}/study/claims.json",
        targets=f"{R}/study/observation_targets.json",
        figures=directory(f"{R}/study/figures"),
    log:
        f"{R}/logs/study.log",
    benchmark:
        f"{R}/benchmarks/study.tsv"
    threads: threads_of("study")
    resources: **main_res("study")
    params:
        points=list(POINTS),
        sweep=config["study"]["sweep"],
    script:
        "../scripts/study.py"
