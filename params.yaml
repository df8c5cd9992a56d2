# Every knob of the build, validated by schemas/params.py before any stage runs.
# The defaults build the small SYNTHETIC fixture InterAct (CI and demos).
# To build the real dataset: point sources.<name>.root at your downloads, body_models.root
# at your SMPL-H/SMPL-X model folder, and set synthetic: false.
seed: 0
task: t2i                 # t2i | a2i | o2h | h2o | p2f | imitation
data_dir: data
synthetic: true

# Enabled sources (remove an entry to disable it) and where each release lies.
sources:
  grab: {root: data/synth-sources/grab}
  behave: {root: data/synth-sources/behave}
  intercap: {root: data/synth-sources/intercap}
  chairs: {root: data/synth-sources/chairs}
  hodome: {root: data/synth-sources/hodome}
  omomo: {root: data/synth-sources/omomo}
  imhd: {root: data/synth-sources/imhd}

body_models:
  root: data/synth-bodies   # smplx layout: <root>/smplx/SMPLX_*.npz, <root>/smplh/SMPLH_*.npz

executor:
  kind: process           # serial | process | ray
  workers: 2
  address: null           # Ray cluster address when kind: ray
  progress: true

synth:
  scale: 1                # clips per source multiplier (1 = CI fixture)
  seed: 0

ingest:
  on_error: skip          # skip: bad items go to rejects.parquet; fail: stop with exit code 1
