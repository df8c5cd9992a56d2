# `resample`, a stage per enabled source (params: sources), in the build DAG that `dvc repro`
# runs from the project root. A file of its own so that its lock (dvc.lock beside it) stays
# small: DVC rewrites a stage's whole lock file after running it, and one lock of every
# stage cost the fixture build ~8 s per stage. Paths are the root's (wdir).
vars:
  - ../../params.yaml
stages:
  resample:
    foreach: ${sources}
    do:
      wdir: ../..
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
