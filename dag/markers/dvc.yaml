# `markers`, a stage per enabled source (params: sources), in the build DAG that `dvc repro`
# runs from the project root. A file of its own so that its lock (dvc.lock beside it) stays
# small: DVC rewrites a stage's whole lock file after running it, and one lock of every
# stage cost the fixture build ~8 s per stage. Paths are the root's (wdir).
vars:
  - ../../params.yaml
stages:
  markers:
    foreach: ${sources}
    do:
      wdir: ../..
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
