# `augment`, a stage per enabled source (params: sources), in the build DAG that `dvc repro`
# runs from the project root. A file of its own so that its lock (dvc.lock beside it) stays
# small: DVC rewrites a stage's whole lock file after running it, and one lock of every
# stage cost the fixture build ~8 s per stage. Paths are the root's (wdir).
vars:
  - ../../params.yaml
stages:
  augment:
    foreach: ${sources}
    do:
      wdir: ../..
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
