# `split`, a stage per enabled source (params: sources), in the build DAG that `dvc repro`
# runs from the project root. A file of its own so that its lock (dvc.lock beside it) stays
# small: DVC rewrites a stage's whole lock file after running it, and one lock of every
# stage cost the fixture build ~8 s per stage. Paths are the root's (wdir).
vars:
  - ../../params.yaml
stages:
  split:
    foreach: ${sources}
    do:
      wdir: ../..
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
