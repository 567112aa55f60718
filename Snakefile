# lipphys: the whole experiment as one DAG. Rules live in workflow/rules/ by stage.
from lipphys.config import validate_config

configfile: "config.yaml"


validate_config(config)


include: "workflow/rules/model.smk"
include: "workflow/rules/synth.smk"
include: "workflow/rules/observe.smk"
include: "workflow/rules/learn.smk"


rule all:
    input:
        rules.mesh.output,
        rules.render.output,
        rules.diagnostics.output,
        rules.evaluate.output,
