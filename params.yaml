# Every knob of the build, validated by schemas/params.py before any stage runs.
# The defaults build the small SYNTHETIC fixture InterAct (CI and demos).
# To build the real dataset: point sources.<name>.root at your downloads, body_models.root
# at your SMPL-H/SMPL-X model folder, and set synthetic: false.
seed: 0
task: t2i                 # t2i | a2i | o2h | h2o | p2f | imitation
data_dir: data
synthetic: true
on_error: skip            # skip: bad items go to rejects.parquet and the stage goes on; fail: exit 1

# Enabled sources (remove an entry to disable it) and where each release lies.
sources:
  grab: {root: data/synth-sources/grab}
  behave: {root: data/synth-sources/behave}
  intercap: {root: data/synth-sources/intercap}
  chairs:                 # the synthetic CHAIRS fixture uses neutral bodies and flat hands
    root: data/synth-sources/chairs
    options: {gender: neutral, flat_hand_mean: true}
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

synth:                    # the SYNTHETIC fixture build (never touches your real folders)
  scale: 1                # clips per source multiplier (1 = CI fixture)
  seed: 0
  bodies_dir: data/synth-bodies
  sources_dir: data/synth-sources
  artifacts: true         # inject each source's typical capture artifacts (clean truth kept)

resample:
  fps: 30
  max_gap: 0.5            # s: shorter gaps in frame times are interpolated, longer ones split
  min_frames: 15          # shorter pieces go to rejects.parquet

align:
  tilt_correction: [behave, intercap, chairs]   # camera-frame sources levelled by the ground normal
  ground_frames: 30       # first frames whose lowest vertex defines y = 0 (0 = all)
  clip_max_frames: 400
  clip_target_frames: 300
  min_clip_frames: 15

markers:
  sets: {smplh: synthetic_smplh, smplx: synthetic_smplx}   # real models: {smplh: smplh, smplx: smplx}
  object_points: 340
  bps_basis: null         # e.g. ../shared/real/interact/bps_basis_set_1024_1.npy; null = seeded basis
  bps_points: 1024
  sdf_spacing: 0.01       # m
  sdf_padding: 0.05       # m
  foot_contact_height: 0.05
  foot_contact_speed: 0.2
  correspondence_poses: 256
  cache_dir: data/cache/object-assets
