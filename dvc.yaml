# The InterAct build DAG (design.md). Every stage is an `interact` subcommand and lists
# exactly the params it reads. The stages that run once per enabled source (params: sources)
# are in dag/<stage>/dvc.yaml, each `foreach` source; `dvc repro` here runs them all, as
# the stages below depend on them. `interact dag check` reads every file.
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

  imitate:                         # the clips of imitate.clips tracked in MuJoCo, raw vs corrected, PD vs MPC
    cmd: interact imitate
    deps:
      - ${data_dir}/release/${imitate.release}
      - ${data_dir}/markers/behave   # the raw clips' sources (imitate.raw / <source> of each clip)
      - ${data_dir}/markers/chairs
      - ${data_dir}/markers/grab
      - ${data_dir}/markers/omomo
      - ${body_models.root}
      - pipeline/__init__.py
      - pipeline/body/__init__.py
      - pipeline/body/forward.py
      - pipeline/body/models.py
      - pipeline/exec
      - pipeline/geometry/__init__.py
      - pipeline/geometry/rotations.py
      - pipeline/io
      - pipeline/release/__init__.py
      - pipeline/release/files.py
      - pipeline/sim
      - pipeline/store
      - schemas
      - stages/__init__.py
      - stages/cli.py
      - stages/common.py
      - stages/imitate.py
    params:
      - data_dir
      - body_models.root
      - imitate
    outs:
      - ${imitate.out}
    metrics:
      - ${imitate.metrics}         # cached, as the other benchmarks': `dvc exp show` compares runs
