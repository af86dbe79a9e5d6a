# The loop: iteration k's robot file (and its probes) from the takes of iterations
# 0 ... k-1 and the files they played (k = 0: the commanded cast). A step the loop
# refuses (a calibration that does not fit, missing takes) leaves sidecars saying why
# and no robot file (--refuse-log); the report and next_trials.csv show it.


rule shape:
    input:
        unpack(step_inputs),
    output:
        csv="results/trajectories/{cast}_iter{iteration}.csv",
        sidecar="results/trajectories/{cast}_iter{iteration}.json",
        probes=PLAN.probe_outputs(),
    log:
        "logs/shape/{cast}_iter{iteration}.log",
    conda:
        "../envs/flycast.yaml"
    params:
        config=CONFIG_FILE,
        flags=step_flags,
        cfg_hash=step_hash,
        code=CODE,
    shell:
        "flycast shape --config {params.config:q} --cast {wildcards.cast}"
        " --iteration {wildcards.iteration} {params.flags}"
        " --output {output.csv:q} --record-refusal > {log:q} 2>&1"
