# `ingest`, a stage per enabled source (params: sources), in the build DAG that `dvc repro`
# runs from the project root. A file of its own so that its lock (dvc.lock beside it) stays
# small: DVC rewrites a stage's whole lock file after running it, and one lock of every
# stage cost the fixture build ~8 s per stage. Paths are the root's (wdir).
vars:
  - ../../params.yaml
stages:
  ingest:
    foreach: ${sources}
    do:
      wdir: ../..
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
        - pipeline/sources/interact_layout.py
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
