# The next commanded trajectory of each cast, shaped from its "before" trials
# (those of the previous iteration; flycast shape skips the rejected ones).
# The file is then
# re-read by flycast check-trajectory: a trajectory that fails it is deleted
# with the failed job, never left for the robot. Switched off by
# workflow.shaping: false.


rule shape:
    input:
        analyses=shape_analyses,
        base=shape_base,
    output:
        csv="results/trajectories/{cast}_iter{iteration}.csv",
        sidecar="results/trajectories/{cast}_iter{iteration}.json",
    log:
        "logs/shape/{cast}_iter{iteration}.log",
    params:
        config=CONFIG_FILE,
        trials=shape_trial_flags,
        flags=shape_flags,
        cfg_hash=CONFIG_HASH,
        code=PKG_FINGERPRINT,
    shell:
        "flycast shape {params.trials} --config {params.config:q}"
        " --cast {wildcards.cast} {params.flags} --iteration {wildcards.iteration}"
        " --out {output.csv:q} > {log:q} 2>&1"
        " && flycast check-trajectory {output.csv:q} --config {params.config:q} >> {log:q} 2>&1"
