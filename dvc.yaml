# The InterAct build DAG (design.md). Every stage is an `interact` subcommand and lists
# exactly the params it reads. `foreach` runs a stage per enabled source (params: sources).
stages:
  synth-bodies:
    cmd: interact synth-bodies
    deps:
      - pipeline/synth/bodies.py
      - pipeline/synth/body_mesh.py
      - pipeline/synth/body_rig.py
      - stages/synth.py
    params:
      - synth.bodies_dir
      - synth.seed
    outs:
      - ${synth.bodies_dir}

  synth-sources:
    cmd: interact synth-sources
    deps:
      - ${synth.bodies_dir}
      - pipeline/synth
      - stages/synth.py
    params:
      - sources
      - synth
    outs:
      - ${synth.sources_dir}

  ingest:
    foreach: ${sources}
    do:
      cmd: interact ingest --source ${key}
      deps:
        - ${item.root}
        - ${body_models.root}
        - pipeline/sources/${key}.py
        - pipeline/sources/base.py
        - pipeline/sources/ingest.py
        - stages/ingest.py
      params:
        - sources.${key}
        - body_models.root
        - on_error
        - synthetic
        - executor
      outs:
        - data/ingest/${key}

  resample:
    foreach: ${sources}
    do:
      cmd: interact resample --source ${key}
      deps:
        - data/ingest/${key}
        - pipeline/motion/resample.py
        - stages/resample.py
      params:
        - resample
        - on_error
        - executor
      outs:
        - data/resample/${key}

  align:
    foreach: ${sources}
    do:
      cmd: interact align --source ${key}
      deps:
        - data/resample/${key}
        - ${body_models.root}
        - pipeline/motion/align.py
        - pipeline/motion/ground.py
        - pipeline/motion/clips.py
        - stages/align.py
      params:
        - align
        - body_models.root
        - on_error
        - executor
      outs:
        - data/align/${key}

  markers:
    foreach: ${sources}
    do:
      cmd: interact markers --source ${key}
      deps:
        - data/align/${key}
        - ${body_models.root}
        - pipeline/body
        - pipeline/features/interaction.py
        - pipeline/objects/assets.py
        - stages/markers.py
      params:
        - markers
        - body_models.root
        - resample.fps
        - seed
        - synthetic
        - on_error
        - executor
      outs:
        - data/markers/${key}
      metrics:
        - metrics/markers/${key}.json:
            cache: false
