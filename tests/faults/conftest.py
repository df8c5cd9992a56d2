"""The fault suite's small inputs: three SYNTHETIC GRAB-like sequences of random motion,
each with its own object (a box, a ball, a can), written as an ingest-stage shard, and the
clean chain resample -> align run on them once per session through the real
`interact` CLI. A fault test copies the stage output it breaks; `ledger` checks what every
stage must keep: each input sequence is in the output or in rejects.parquet."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh

from pipeline.store import StageReader, StageWriter
from tests.stages.conftest import interact, write_params
from tests.store.factories import make_sequences

SOURCE = "grab"
N_SEQ = 3
# seq_id -> its object; the fault tests break one of them
OBJECTS = {"box": trimesh.creation.box((0.12, 0.10, 0.08)), "ball": trimesh.creation.icosphere(2, 0.06),
           "can": trimesh.creation.cylinder(0.04, 0.12, sections=12)}
SEQ_IDS = [f"{SOURCE}/s{i}_{name}_lift" for i, name in enumerate(OBJECTS)]
CHAIN = ("resample", "align")  # after ingest, in order
# the faults are about the ledger and the messages, not the assets' resolution: a coarse SDF
# grid and few poses for markers' SMPL-H / SMPL-X correspondence figure
FAST_MARKERS = {"markers.sdf_spacing": 0.03, "markers.correspondence_poses": 4}


def ingest_shard(out: Path, objects: dict[str, trimesh.Trimesh] = OBJECTS) -> Path:
    """An ingest-stage output of `SEQ_IDS`: SYNTHETIC random 30 fps SMPL-X motion (poses a
    fifth of make_sequences' unit normal, the body 1 m up, the object near it at scale 1)."""
    with StageWriter(out, "ingest", SOURCE, synthetic=True) as w:
        for sid, name, (row, frames, statics) in zip(SEQ_IDS, objects, make_sequences(N_SEQ, seed=7, min_frames=40,
                                                                                       max_frames=60), strict=True):
            w.n_input += 1
            n = row["n_frames"]
            frames = {k: v * 0.2 for k, v in frames.items()}
            frames["body/transl"] += np.float32([0.0, 1.0, 0.0])
            frames["object/translation"] += np.float32([0.3, 1.0, 0.2])
            if "object/scale" in frames:
                frames["object/scale"] = np.ones_like(frames["object/scale"])
            w.add_sequence({**row, "seq_id": sid, "object": name, "num_betas": 16,
                            "world_to_yup": np.eye(3).ravel().tolist()},
                           {**frames, "time": np.arange(n) / 30.0}, statics)
        for name, mesh in objects.items():
            w.add_object(name, {"vertices": np.asarray(mesh.vertices - mesh.vertices.mean(0), np.float32),
                                "faces": np.asarray(mesh.faces, np.int64)})
    return out


def fault_params(folder: Path, bodies: Path, **overrides) -> Path:
    """params.yaml of a project in ``folder``: the one source, the SYNTHETIC models ``bodies``,
    a serial executor without progress bars, markers' cheap settings (`FAST_MARKERS`), then
    ``overrides`` (`write_params`' keys)."""
    return write_params(folder, **{"body_models.root": str(bodies), "executor.kind": "serial",
                                   "executor.progress": False, **FAST_MARKERS,
                                   "sources": {SOURCE: {"root": str(folder / "sources" / SOURCE)}}, **overrides})


def run_stage(stage: str, params: Path, src: Path, out: Path, *args: str):
    """`interact <stage> --source grab --in src --out out` in this process."""
    extra = ("--metrics", str(out.with_suffix(".json"))) if stage == "markers" else ()
    return interact(stage, "--source", SOURCE, "--in", str(src), "--out", str(out), "-p", str(params),
                    *extra, *args, cwd=params.parent)


@pytest.fixture(scope="session")
def chain(tmp_path_factory, body_models_root) -> Path:
    """A project folder whose data/<stage>/grab holds the clean ingest shard and the outputs
    of `CHAIN` on it (its params.yaml beside data/)."""
    folder = tmp_path_factory.mktemp("fault-chain")
    params = fault_params(folder, body_models_root)
    previous = ingest_shard(folder / "data" / "ingest" / SOURCE)
    for stage in CHAIN:
        out = folder / "data" / stage / SOURCE
        res = run_stage(stage, params, previous, out)
        assert res.returncode == 0, f"{stage}: {res.stderr[-3000:]}"
        assert f"{stage} {SOURCE}: {N_SEQ} in, {N_SEQ} out, 0 rejected" in res.stderr, res.stderr[-2000:]
        previous = out
    return folder


def stage_output(chain: Path, stage: str) -> Path:
    return chain / "data" / stage / SOURCE


def copy_output(chain: Path, stage: str, to: Path) -> Path:
    """A copy of the clean chain's ``stage`` output at ``to`` (to break or to replace)."""
    return Path(shutil.copytree(stage_output(chain, stage), to))


def ledger(src: Path, out: Path) -> tuple[StageReader, dict[str, str]]:
    """The output ``out`` of a stage run on ``src`` and its rejects (item -> reason), asserting
    the ledger: n_input in the manifest is the number of input sequences and equals output
    rows + rejected sequences, and each input sequence is either rejected by its seq_id or in
    the output (as itself or, after align, as its clip ``<seq_id>_<k>``), each output row of
    one input."""
    reader = StageReader(out)
    m = reader.manifest()
    inputs = StageReader(src).seq_ids
    rejects = {r["item"]: r["reason"] for r in reader.rejects().to_pylist()}
    rejected = set(rejects)
    assert m.n_input == len(inputs) == m.n_sequences + len(rejected) and m.n_rejected == len(rejects), m
    parent = {o: [sid for sid in inputs if o == sid or o.startswith(f"{sid}_")] for o in reader.seq_ids}
    assert all(len(p) == 1 for p in parent.values()), parent
    kept = {p[0] for p in parent.values()}
    assert sorted(kept | rejected) == sorted(inputs) and not kept & rejected, (inputs, rejects)
    return reader, rejects
