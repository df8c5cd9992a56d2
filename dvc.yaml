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
        - pipeline/motion/world.py
        - pipeline/text/annotations.py
        - stages/align.py
      params:
        - align
        - sources.${key}          # annotations: the segment files clips are cut at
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
        - pipeline/features/clip.py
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

  correct:
    foreach: ${sources}
    do:
      cmd: interact correct --source ${key}
      deps:
        - data/markers/${key}
        - ${body_models.root}
        - pipeline/optim
        - pipeline/quality
        - pipeline/body
        - pipeline/features
        - stages/correct.py
        - stages/optim_common.py
        - stages/markers.py
      params:
        - correct
        - markers.sets
        - markers.foot_contact_height
        - markers.foot_contact_speed
        - resample.fps
        - body_models.root
        - synthetic
        - on_error
        - executor
      outs:
        - data/correct/${key}
      metrics:
        - metrics/correct/${key}.json:
            cache: false

  augment:
    foreach: ${sources}
    do:
      cmd: interact augment --source ${key}
      deps:
        - data/correct/${key}
        - ${body_models.root}
        - pipeline/optim
        - pipeline/quality
        - pipeline/body
        - pipeline/features
        - stages/augment.py
        - stages/optim_common.py
        - stages/markers.py
      params:
        - augment
        - seed
        - markers.sets
        - markers.foot_contact_height
        - markers.foot_contact_speed
        - resample.fps
        - body_models.root
        - synthetic
        - on_error
        - executor
      outs:
        - data/augment/${key}
      metrics:
        - metrics/augment/${key}.json:
            cache: false

  filter:
    foreach: ${sources}
    do:
      cmd: interact filter --source ${key}
      deps:
        - data/augment/${key}
        - pipeline/optim/filter.py
        - pipeline/quality/summary.py
        - stages/filter.py
        - stages/optim_common.py
      params:
        - filter
        - synthetic
        - on_error
        - executor
      outs:
        - data/filter/${key}
      metrics:
        - metrics/filter/${key}.json:
            cache: false
        - metrics/quality/${key}.json:
            cache: false

  annotate:
    foreach: ${sources}
    do:
      cmd: interact annotate --source ${key}
      deps:
        - data/filter/${key}
        - ${synth.sources_dir}/truth/${key}
        - pipeline/text
        - stages/annotate.py
      params:
        - annotate
        - sources.${key}
        - synthetic
        - synth.sources_dir
        - resample.fps
        - executor.progress
      outs:
        - data/annotate/${key}
      metrics:
        - metrics/annotate/${key}.json:
            cache: false

  split:
    foreach: ${sources}
    do:
      cmd: interact split --source ${key}
      deps:
        - data/annotate/${key}
        - pipeline/split
        - stages/split.py
        - stages/annotate.py
      params:
        - split
        - seed
        - synthetic
        - executor.progress
      outs:
        - data/split/${key}
      metrics:
        - metrics/split/${key}.json:
            cache: false

  release:
    cmd: interact release
    deps:
      - data/split
      - metrics/quality
      - pipeline/release
      - pipeline/store
      - pipeline/split/assign.py
      - schemas/release.py
      - stages/release.py
    params:
      - release
      - sources
      - synthetic
      - on_error
      - executor.progress
    outs:
      - data/release
    metrics:
      - metrics/release.json:
          cache: false

  card:
    cmd: interact card
    deps:
      - data/release
      - metrics/quality
      - ${body_models.root}
      - pipeline/render
      - pipeline/release/counts.py
      - pipeline/release/inputs.py
      - pipeline/body
      - stages/card.py
    params:
      - seed
      - data_dir
      - body_models.root
      - release.quality_dir
      - executor.progress
    outs:
      - data/card
