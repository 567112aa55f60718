# Training and results (paper sections 4-5).

rule rest_state:
    input:
        mesh="results/model/initial_mesh.npz",
        normalized="results/observe/normalized.npz",
    output:
        rest="results/model/rest_model.npz",
    log:
        "results/logs/rest_state.log",
    params:
        rest_frame=config["model"]["rest_frame"],
    script:
        "../scripts/rest_state.py"


rule deform:
    input:
        rest="results/model/rest_model.npz",
        normalized="results/observe/normalized.npz",
    output:
        displacements="results/train/displacements.npz",
    log:
        "results/logs/deform.log",
    benchmark:
        "results/benchmarks/deform.tsv"
    params:
        n_train=config["model"]["n_train"],
    script:
        "../scripts/deform.py"


rule learn:
    input:
        displacements="results/train/displacements.npz",
    output:
        modes="results/train/modes.npz",
    log:
        "results/logs/learn.log",
    params:
        n_modes=config["model"]["n_modes"],
    script:
        "../scripts/learn.py"


rule evaluate:
    # Evaluation side: may read ground truth.
    input:
        modes="results/train/modes.npz",
        displacements="results/train/displacements.npz",
        rest="results/model/rest_model.npz",
        truth="results/synth/truth.npz",
        scene="results/synth/scene.json",
        mesh="results/model/initial_mesh.npz",
    output:
        table="results/metrics/table1.csv",
        metrics="results/metrics/metrics.json",
    log:
        "results/logs/evaluate.log",
    benchmark:
        "results/benchmarks/evaluate.tsv"
    params:
        n_modes=config["model"]["n_modes"],
        noise_var=config["model"]["noise_var"],
        normalize=config["observe"]["normalize"],
    script:
        "../scripts/evaluate.py"
