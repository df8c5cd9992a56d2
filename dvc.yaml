# The InterAct build DAG (design.md). Every stage is an `interact` subcommand and lists
# exactly the params it reads. `foreach` runs a stage per enabled source (params: sources).
stages:
  synth-bodies:
    cmd: interact synth-bodies
    deps:
      - pipeline/__init__.py
      - pipeline/body
      - pipeline/exec
      - pipeline/features
      - pipeline/geometry
      - pipeline/io
      - pipeline/motion/__init__.py
      - pipeline/motion/canonical.py
      - pipeline/motion/world.py
      - pipeline/render
      - pipeline/store
      - pipeline/synth
      - schemas
      - stages/__init__.py
      - stages/cli.py
      - stages/common.py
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
      - pipeline/__init__.py
      - pipeline/body
      - pipeline/exec
      - pipeline/features
      - pipeline/geometry
      - pipeline/io
      - pipeline/motion/__init__.py
      - pipeline/motion/canonical.py
      - pipeline/motion/world.py
      - pipeline/render
      - pipeline/store
      - pipeline/synth
      - schemas
      - stages/__init__.py
      - stages/cli.py
      - stages/common.py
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
        - pipeline/__init__.py
        - pipeline/body/__init__.py
        - pipeline/body/forward.py
        - pipeline/body/models.py
        - pipeline/exec
        - pipeline/geometry
        - pipeline/io
        - pipeline/sources/__init__.py
        - pipeline/sources/base.py
        - pipeline/sources/common.py
        - pipeline/sources/ingest.py
        - pipeline/store
        - schemas
        - stages/__init__.py
        - stages/cli.py
        - stages/common.py
        - stages/ingest.py
        - pipeline/sources/${key}.py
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
        - pipeline/__init__.py
        - pipeline/exec
        - pipeline/geometry/__init__.py
        - pipeline/geometry/rotations.py
        - pipeline/motion/__init__.py
        - pipeline/motion/resample.py
        - pipeline/store
        - schemas
        - stages/__init__.py
        - stages/cli.py
        - stages/common.py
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
        - pipeline/__init__.py
        - pipeline/body
        - pipeline/exec
        - pipeline/features
        - pipeline/geometry
        - pipeline/io
        - pipeline/motion
        - pipeline/store
        - pipeline/text
        - schemas
        - stages/__init__.py
        - stages/align.py
        - stages/cli.py
        - stages/common.py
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
        - pipeline/__init__.py
        - pipeline/body
        - pipeline/exec
        - pipeline/features
        - pipeline/geometry
        - pipeline/io
        - pipeline/motion/__init__.py
        - pipeline/motion/canonical.py
        - pipeline/motion/world.py
        - pipeline/objects
        - pipeline/store
        - schemas
        - stages/__init__.py
        - stages/cli.py
        - stages/common.py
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

  hand-limits:
    cmd: interact hand-limits
    deps:
      - data/align/grab           # one per hand_limits.sources (tests/stages/test_correct_stages.py checks)
      - pipeline/__init__.py
      - pipeline/exec
      - pipeline/optim/__init__.py
      - pipeline/optim/hand_limits.py
      - pipeline/store
      - schemas
      - stages/__init__.py
      - stages/cli.py
      - stages/common.py
      - stages/hand_limits.py
    params:
      - hand_limits
    outs:
      - ${hand_limits.out}

  correct:
    foreach: ${sources}
    do:
      cmd: interact correct --source ${key}
      deps:
        - data/markers/${key}
        - ${correct.hand_limits}     # the hand-limits stage's file
        - ${body_models.root}
        - pipeline/__init__.py
        - pipeline/body
        - pipeline/exec
        - pipeline/features
        - pipeline/geometry
        - pipeline/io
        - pipeline/motion/__init__.py
        - pipeline/motion/canonical.py
        - pipeline/motion/world.py
        - pipeline/optim
        - pipeline/quality
        - pipeline/store
        - schemas
        - stages/__init__.py
        - stages/cli.py
        - stages/common.py
        - stages/correct.py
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
        - pipeline/__init__.py
        - pipeline/body
        - pipeline/exec
        - pipeline/features
        - pipeline/geometry
        - pipeline/io
        - pipeline/motion/__init__.py
        - pipeline/motion/canonical.py
        - pipeline/motion/world.py
        - pipeline/optim
        - pipeline/quality
        - pipeline/store
        - schemas
        - stages/__init__.py
        - stages/augment.py
        - stages/cli.py
        - stages/common.py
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
        - pipeline/__init__.py
        - pipeline/exec
        - pipeline/optim/__init__.py
        - pipeline/optim/columns.py
        - pipeline/optim/filter.py
        - pipeline/optim/offsets.py
        - pipeline/quality/__init__.py
        - pipeline/quality/summary.py
        - pipeline/store
        - schemas
        - stages/__init__.py
        - stages/cli.py
        - stages/common.py
        - stages/filter.py
      params:
        - filter
        - augment.horizontal_range_m   # the filter checks its displacement bound is reachable
        - augment.vertical_range_m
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
        - pipeline/__init__.py
        - pipeline/exec
        - pipeline/store
        - pipeline/text
        - schemas
        - stages/__init__.py
        - stages/annotate.py
        - stages/cli.py
        - stages/common.py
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
        - pipeline/__init__.py
        - pipeline/exec
        - pipeline/split
        - pipeline/store
        - schemas
        - stages/__init__.py
        - stages/cli.py
        - stages/common.py
        - stages/split.py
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
      - pipeline/__init__.py
      - pipeline/exec
      - pipeline/release
      - pipeline/store
      - schemas
      - stages/__init__.py
      - stages/cli.py
      - stages/common.py
      - stages/release.py
    params:
      - release
      - markers.sets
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
      - pipeline/__init__.py
      - pipeline/body
      - pipeline/exec
      - pipeline/features
      - pipeline/geometry
      - pipeline/io
      - pipeline/motion/__init__.py
      - pipeline/motion/canonical.py
      - pipeline/motion/world.py
      - pipeline/release
      - pipeline/render
      - pipeline/store
      - schemas
      - stages/__init__.py
      - stages/card.py
      - stages/cli.py
      - stages/common.py
    params:
      - seed
      - data_dir
      - body_models.root
      - release.quality_dir
      - executor.progress
    outs:
      - data/card

  # --- benchmarks: read data/release only ------------------------------------------------
  evaluator:                     # the contrastive text <-> interaction feature extractor of the text metrics
    cmd: interact evaluator
    deps:
      - ${data_dir}/release/${evaluator.release}
      - pipeline/__init__.py
      - pipeline/bench
      - pipeline/exec
      - pipeline/features
      - pipeline/geometry
      - pipeline/motion/__init__.py
      - pipeline/motion/canonical.py
      - pipeline/motion/world.py
      - pipeline/quality/__init__.py
      - pipeline/quality/distances.py
      - pipeline/quality/metrics.py
      - pipeline/release
      - pipeline/store
      - pipeline/text
      - schemas
      - stages/__init__.py
      - stages/cli.py
      - stages/common.py
      - stages/evaluator.py
    params:
      - seed
      - data_dir
      - evaluator
    outs:
      - ${evaluator.out}
    # benchmark metrics and plots are cached (unlike the data half's, kept out of git in
    # metrics/): `dvc exp show` / `dvc plots diff` read each experiment's copy from the cache
    metrics:
      - ${evaluator.log_dir}/metrics.json
    plots:
      - ${evaluator.log_dir}/plots/metrics:
          x: step

  ground-truth:                  # the "Ground Truth" row of the param task: its test split scored against itself
    cmd: interact evaluate --ground-truth --checkpoint ${evaluate.checkpoint} --out metrics/ground_truth/${task}.json
    deps:
      - ${data_dir}/release/${evaluate.release}
      - ${evaluate.checkpoint}   # the evaluator stage's (text metrics of t2i / a2i)
      - pipeline/__init__.py
      - pipeline/bench
      - pipeline/body/__init__.py
      - pipeline/body/marker_sets
      - pipeline/exec
      - pipeline/features
      - pipeline/geometry
      - pipeline/motion/__init__.py
      - pipeline/motion/canonical.py
      - pipeline/motion/world.py
      - pipeline/quality/__init__.py
      - pipeline/quality/distances.py
      - pipeline/quality/metrics.py
      - pipeline/release
      - pipeline/store
      - pipeline/text
      - schemas
      - stages/__init__.py
      - stages/cli.py
      - stages/common.py
      - stages/evaluate.py
    params:
      - task
      - data_dir
      - evaluate
    metrics:
      - metrics/ground_truth/${task}.json   # cached, as the evaluator's: `dvc exp show` compares tasks

  train:                         # the generator of the param task: trained, its test split sampled and scored beside the baseline
    cmd: interact train
    deps:
      - ${data_dir}/release/${train.release}
      - ${train.evaluator}       # the evaluator stage's (text metrics of t2i / a2i)
      - pipeline/__init__.py
      - pipeline/bench
      - pipeline/body/__init__.py
      - pipeline/body/marker_sets
      - pipeline/exec
      - pipeline/features
      - pipeline/geometry
      - pipeline/motion/__init__.py
      - pipeline/motion/canonical.py
      - pipeline/motion/world.py
      - pipeline/quality/__init__.py
      - pipeline/quality/distances.py
      - pipeline/quality/metrics.py
      - pipeline/release
      - pipeline/store
      - pipeline/text
      - schemas
      - stages/__init__.py
      - stages/cli.py
      - stages/common.py
      - stages/train.py
    params:
      - task
      - seed
      - data_dir
      - train
    outs:
      - ${train.out}:
          persist: true          # checkpoint.pt stays between runs: a killed run resumes, more steps continue
    metrics:
      - metrics/${task}.json     # cached, as the evaluator's: `dvc exp show` compares tasks
    plots:
      - ${train.log_dir}/plots/metrics:
          x: step
