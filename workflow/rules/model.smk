# The paper's physical model (section 2).

rule mesh:
    output:
        npz="results/model/initial_mesh.npz",
        vtk="results/model/initial_mesh.vtk",
    log:
        "results/logs/mesh.log",
    params:
        mesh=config["mesh"],
    script:
        "../scripts/mesh.py"
