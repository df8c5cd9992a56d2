# `annotate`, a stage per enabled source (params: sources), in the build DAG that `dvc repro`
# runs from the project root. A file of its own so that its lock (dvc.lock beside it) stays
# small: DVC rewrites a stage's whole lock file after running it, and one lock of every
# stage cost the fixture build ~8 s per stage. Paths are the root's (wdir).
vars:
  - ../../params.yaml
stages:
  annotate:
    foreach: ${sources}
    do:
      wdir: ../..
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
