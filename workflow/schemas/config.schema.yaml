$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  config/config.yaml of the flycast-analysis workflow, after it is merged over
  the package defaults (flycast_analysis/config/defaults.yaml holds every
  default, this file only the types). The `workflow` section is checked here,
  key by key; every other section is a section of the package configuration,
  checked key by key by the package before any job starts
  (flycast_analysis.run.resolve_run_config: unknown keys, wrong types and
  out-of-range values; also `flycast check-config --config FILE`); the message
  names the dotted key.
type: object
additionalProperties: false
properties:
  workflow:
    description: What the pipeline runs on and what it produces.
    type: object
    additionalProperties: false
    properties:
      raw_dir:
        description: >
          Folder of real trials: every `*.csv` (Motive CSV) and `*.c3d` file
          directly in it (names of letters, digits, `_` and `-`) is one take;
          any other entry (hidden ones aside) is a rejected row. Never written.
        type: string
        minLength: 1
      trials_sheet:
        description: >
          Optional tab-separated sheet of per-take metadata (columns trial,
          cast, iteration, purpose, tip_marker, handle_markers, trajectory,
          notes), named `*.tsv`. The default path may be missing (an empty
          sheet); any other path must exist.
        type: string
        minLength: 1
      casts:
        description: >
          The casts the lab runs (presets of the `casts` section): each has a loop
          (with an empty raw folder, the simulator plays it, or the plan asks for
          its first takes).
        type: array
        items: {type: string, pattern: "^[A-Za-z0-9-]+$"}
        minItems: 1
        uniqueItems: true
      synthetic:
        description: The embedded default, synthetic trials made with the bundled simulator.
        type: object
        additionalProperties: false
        properties:
          enabled_when_no_raw:
            description: >
              Make synthetic trials when `raw_dir` holds no trial (false: an
              empty raw folder gives empty tables and a report saying so).
            type: boolean
          seed:
            description: >
              Base seed; each take's seed (rod perturbation and marker noise)
              is derived from it and the take's name.
            type: integer
            minimum: 0
          rod_perturbation_frac:
            description: >
              Half-width of the uniform relative perturbation of each joint's
              stiffness and damping and each link's mass (and inertia) [-]
              (our choice: 2 %, a real rig's trial-to-trial variation).
            type: number
            minimum: 0
            exclusiveMaximum: 1
          noise_mm:
            description: Marker noise standard deviation [mm] (the paper's stated accuracy, 0.1 mm).
            type: number
            minimum: 0
          format_version:
            description: Motive CSV format version of the synthetic files.
            type: string
            enum: ["1.25", "1.23"]
          units:
            description: Length units of the synthetic files.
            type: string
            enum: [mm, m]
      synthetic_iterations:
        description: >
          Iterations of the loop the bundled simulator plays when raw_dir is
          empty: it records the takes of iterations 0 ... this [count].
        type: integer
        minimum: 0
        maximum: 20
      shaping:
        description: >
          Design each cast's next robot file from its takes (the loop: flycast
          shape), and, for synthetic takes, play them.
        type: boolean
      studies:
        description: Run the simulation studies (Table 2, Figs. 6-10, robustness) and put them in the report.
        type: boolean
      study_names:
        description: The `flycast study NAME` runs to make when `studies` is true.
        type: array
        items: {type: string, pattern: "^[a-z0-9][a-z0-9-]*$"}
        uniqueItems: true
      analyze_batch:
        description: >
          Trials analysed per job (flycast analyze-batch; 1 = one flycast analyze
          job per trial; auto = one job per trial up to 16 trials, else batches of
          ceil(trials / 16)). Larger batches pay the start of a flycast process once
          per batch; a new trial then reruns its batch. The results do not depend on it.
        oneOf:
          - {type: integer, minimum: 1, maximum: 100000}
          - {type: string, enum: [auto]}
      sweep_chunks:
        description: >
          Jobs the gamma_in x beta sweep (Fig. 8) is split into (interleaved
          cells, one core each; a cluster spreads them). The numbers do not
          depend on it.
        type: integer
        minimum: 1
        maximum: 10000
  rod: {type: object, description: "Rod parameters (Table 1); checked by the package."}
  arm: {type: object, description: "Arm geometry; checked by the package."}
  casts: {type: object, description: "Named Gaussian cast presets; checked by the package."}
  simulation: {type: object, description: "Simulation step and duration; checked by the package."}
  export: {type: object, description: "Synthetic Motive export options; checked by the package."}
  tracks: {type: object, description: "Rod tracking options; checked by the package."}
  analysis: {type: object, description: "RSP, identification and metrics options; checked by the package."}
  shaping: {type: object, description: "Trajectory shaping options; checked by the package."}
  limits: {type: object, description: "Robot joint limits; checked by the package."}
  studies: {type: object, description: "Simulation study options; checked by the package."}
  loop: {type: object, description: "The lab's loop (update, repeats, bounds, twin); checked by the package."}
  robot: {type: object, description: "The controller's joint names, convention, offsets, signs and rate; checked by the package."}
