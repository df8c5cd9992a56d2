# `filter`, a stage per enabled source (params: sources), in the build DAG that `dvc repro`
# runs from the project root. A file of its own so that its lock (dvc.lock beside it) stays
# small: DVC rewrites a stage's whole lock file after running it, and one lock of every
# stage cost the fixture build ~8 s per stage. Paths are the root's (wdir).
vars:
  - ../../params.yaml
stages:
  filter:
    foreach: ${sources}
    do:
      wdir: ../..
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
