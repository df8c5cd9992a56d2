# `align`, a stage per enabled source (params: sources), in the build DAG that `dvc repro`
# runs from the project root. A file of its own so that its lock (dvc.lock beside it) stays
# small: DVC rewrites a stage's whole lock file after running it, and one lock of every
# stage cost the fixture build ~8 s per stage. Paths are the root's (wdir).
vars:
  - ../../params.yaml
stages:
  align:
    foreach: ${sources}
    do:
      wdir: ../..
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
