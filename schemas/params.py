"""params.yaml as typed models: every knob of every stage, validated before any work.

Unknown or misspelt keys, wrong types and out-of-range values all fail with one message
naming the key, the value and what is allowed (`ParamsError`, exit code 2 on the CLI).
Later stages add their section here and in params.yaml together.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, Field, ValidationError, field_validator, model_validator

from schemas.agree import SettingsConflict, at_most
from schemas.annotate import AnnotateParams
from schemas.bench import EvaluateParams, EvaluatorParams, TrainParams
from schemas.optim import AugmentParams, CorrectParams, FilterParams, HandLimitsParams
from schemas.section import _Section
from schemas.sim import ImitateParams
from schemas.split import SplitParams

SOURCE_NAMES = ("grab", "behave", "intercap", "chairs", "hodome", "omomo", "imhd")
TASKS = ("t2i", "a2i", "o2h", "h2o", "p2f", "imitation")


class SourceParams(_Section):
    root: Path
    """Folder of this source's release exactly as downloaded (or the synthetic fixture)."""
    annotations: Path | None = None
    """Optional segment annotations (InterAct `text#start#end` CSV or HumanML3D text folder)."""
    options: dict[str, str | float | int | bool | None] = {}
    """Adapter-specific options, validated by the adapter's own `Options` model."""
    format: Literal["native", "interact"] = "native"
    """How the release lies under root: the source's own release (native), or the official
    InterAct processed layout (interact: pipeline/sources/interact_layout.py)."""


class BodyModelParams(_Section):
    root: Path
    """Folder in the smplx layout: <root>/smplx/SMPLX_NEUTRAL.npz, <root>/smplh/SMPLH_MALE.pkl, ..."""


class ExecutorParams(_Section):
    kind: Literal["serial", "process", "ray"] = "process"
    """serial: in the stage process; process: local process pool; ray: a Ray cluster."""
    start_method: Literal["auto", "fork", "spawn", "forkserver"] = "auto"
    """Process pool start method; auto: fork (fast start; the workers run torch on one
    thread) unless CUDA is initialised in the stage process, correct/augment ask for more
    than one thread per worker, or the platform lacks fork; then spawn."""
    workers: int = Field(2, ge=1, le=4096)
    """Parallel workers (processes, or Ray CPUs)."""
    address: str | None = None
    """Ray cluster address (kind: ray): null or ``local`` starts a local Ray of ``workers`` CPUs;
    ``auto`` joins the running cluster of this machine; ``host:port`` / ``ray://host:port`` joins
    that one. Each task takes the stage's torch threads as CPUs and, where the stage's
    ``device`` is cuda and the cluster has GPUs, one GPU."""
    progress: bool = True
    """Show a progress bar on per-sequence loops."""


class SynthParams(_Section):
    scale: int = Field(1, ge=1, le=1000)
    """Multiplies the number of synthetic clips per source (1 = the CI fixture)."""
    seed: int = Field(0, ge=0)
    """Seed of every random choice in the synthetic build."""
    bodies_dir: Path = Path("data/synth-bodies")
    """Where synth-bodies writes the SYNTHETIC body models (point body_models.root here)."""
    sources_dir: Path = Path("data/synth-sources")
    """Where synth-sources writes the SYNTHETIC native-format sources (one folder each)."""
    artifacts: bool = True
    """Inject each source's typical capture artifacts (recorded; clean truth kept alongside)."""


class ResampleParams(_Section):
    fps: float = Field(30.0, gt=0, le=1000)
    """Target frame rate of every sequence."""
    max_gap: float = Field(0.5, ge=0, le=60)
    """Seconds: gaps in frame times up to this are interpolated across, longer ones split."""
    min_frames: int = Field(15, ge=2)
    """Pieces shorter than this after splitting are rejected (recorded in rejects.parquet)."""


class AlignParams(_Section):
    tilt_correction: list[str] = ["behave", "intercap", "chairs"]
    """Sources in a camera frame whose ground plane is levelled from the data (ground normal)."""
    ground_frames: int = Field(30, ge=0)
    """Frames at the start whose lowest body/object vertex defines y = 0 (0 = all frames)."""
    ground_sample_frames: int = Field(100, ge=2, le=100000)
    """Frames per sequence (spread evenly) whose vertices feed the ground-plane fit of its
    camera set-up (tilt_correction sources; all sequences of a set-up are pooled)."""
    ground_contact_band: float = Field(1e-4, ge=0.0, le=0.1)
    """m: per body or object and frame, the vertices this close to its lowest one are its contacts."""
    ground_inlier: float = Field(0.005, gt=0.0, le=0.1)
    """m: contacts this close to the fitted ground plane support it (farther: not touching)."""
    clip_max_frames: int = Field(400, ge=2)
    """No clip is longer than this (frames at the target fps)."""
    clip_target_frames: int = Field(300, ge=2)
    """Average clip length to aim for when cutting without annotations."""
    min_clip_frames: int = Field(15, ge=2)
    """Clips shorter than this are rejected."""

    @field_validator("tilt_correction")
    @classmethod
    def _sources(cls, value: list[str]) -> list[str]:
        for name in value:
            if name not in SOURCE_NAMES:
                raise ValueError(f"unknown source {name!r}; allowed: {', '.join(SOURCE_NAMES)}")
        return value

    @model_validator(mode="after")
    def _clip_lengths(self) -> AlignParams:
        # even_cuts aims at the target but never exceeds the maximum, and clips under the
        # minimum are rejected: min > max keeps no clip, target > max is never reached
        at_most(self, "min_clip_frames", "clip_max_frames", "every clip would be rejected as too short")
        at_most(self, "clip_target_frames", "clip_max_frames", "clips are cut at the maximum, so the target is never reached")
        at_most(self, "min_clip_frames", "clip_target_frames", "clips aimed at the target would be rejected as too short")
        return self


class MarkerParams(_Section):
    sets: dict[Literal["smplh", "smplx"], str] = {"smplh": "synthetic_smplh", "smplx": "synthetic_smplx"}
    """Marker set per body-model family: smplh / smplx (packaged: the published ids, for real
    body models), the name of a set in body_models.root (``<root>/<name>.json``; synth-bodies
    writes synthetic_smplh / synthetic_smplx beside its models), or a .json path."""
    object_points: int = Field(340, ge=16, le=100000)
    """Surface points per object for the eta feature."""
    bps_basis: Path | None = None
    """Published BPS basis (.npy, 1024 x 3), e.g. bps_basis_set_1024_1.npy; null: a seeded basis."""
    bps_points: int = Field(1024, ge=8, le=100000)
    """Basis size when generating one."""
    sdf_spacing: float = Field(0.01, gt=0.0005, le=0.1)
    """Metres between SDF grid nodes (1 cm keeps the error near the surface under 2 mm)."""
    sdf_padding: float = Field(0.05, ge=0, le=1)
    """Metres of grid beyond the object's bounds."""
    foot_contact_height: float = Field(0.05, gt=0, le=0.5)
    """A foot marker lower than this (m) and ..."""
    foot_contact_speed: float = Field(0.2, gt=0, le=5)
    """... slower than this (m/s) is in contact with the ground."""
    correspondence_poses: int = Field(256, ge=1, le=100000)
    """Random poses for the SMPL-H <-> SMPL-X marker error figure in metrics."""
    cache_dir: Path = Path("data/cache/object-assets")
    """Object assets are computed once per mesh and kept here (content-addressed)."""



class ReleaseParams(_Section):
    version: str = Field("1.0", min_length=1)
    """Dataset version written into each release's manifest.json."""
    normalise: list[str] = ["markers", "joints", "features/*", "object/rotation", "object/translation"]
    """Frame arrays (names or fnmatch patterns) that get train-split mean/std per task."""
    std_floor: float = Field(1e-5, gt=0, le=1)
    """std below this is stored as this, so constant features divide by it, not by 0."""
    quality_dir: Path = Path("metrics/quality")
    """Per-source quality figures (<source>.json, keys raw/corrected/augmented); absent is noted."""


class Params(_Section):
    """The whole of params.yaml."""

    seed: int = Field(0, ge=0)
    """Global seed (splits, augmentation, training)."""
    task: Literal["t2i", "a2i", "o2h", "h2o", "p2f", "imitation"] = "t2i"
    """Benchmark task: `dvc exp run -S task=h2o`."""
    data_dir: Path = Path("data")
    """Where stages write data/<stage>/<source>/."""
    on_error: Literal["skip", "fail"] = "skip"
    """Any stage: skip records a bad item in rejects.parquet and goes on; fail stops with exit 1."""
    synthetic: bool = True
    """True for the built-in fixture build; set false when the roots point at real downloads."""
    sources: dict[str, SourceParams]
    """Enabled sources (the dvc.yaml foreach list) and where each one lies."""
    body_models: BodyModelParams
    executor: ExecutorParams = ExecutorParams()
    synth: SynthParams = SynthParams()
    resample: ResampleParams = ResampleParams()
    align: AlignParams = AlignParams()
    markers: MarkerParams = MarkerParams()
    hand_limits: HandLimitsParams = HandLimitsParams()
    correct: CorrectParams = CorrectParams()
    augment: AugmentParams = AugmentParams()
    filter: FilterParams = FilterParams()
    annotate: AnnotateParams = AnnotateParams()
    split: SplitParams = SplitParams()
    release: ReleaseParams = ReleaseParams()
    evaluator: EvaluatorParams = EvaluatorParams()
    evaluate: EvaluateParams = EvaluateParams()
    train: TrainParams = TrainParams()
    imitate: ImitateParams = ImitateParams()

    @field_validator("sources")
    @classmethod
    def _known_sources(cls, value: dict[str, SourceParams]) -> dict[str, SourceParams]:
        unknown = sorted(set(value) - set(SOURCE_NAMES))
        if unknown:
            raise ValueError(f"unknown source {unknown[0]!r}; allowed: {', '.join(SOURCE_NAMES)}")
        if not value:
            raise ValueError(f"no source enabled; list at least one of {', '.join(SOURCE_NAMES)}")
        return value


class ParamsError(ValueError):
    """params.yaml is not valid; the message names the key, the value and what is allowed."""


def _allowed(model: type[BaseModel], loc: tuple) -> str:
    """The field names allowed at ``loc`` (the parent of the offending key)."""
    for key in loc[:-1]:
        field = model.model_fields.get(str(key)) if isinstance(key, str) else None
        if field is None:
            if key in SOURCE_NAMES:
                model = SourceParams
                continue
            return ""
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            model = ann
        elif str(key) == "sources":
            model = SourceParams
        else:
            return ""
    return ", ".join(model.model_fields)


def _message(err: ValidationError, path: str, model: type[BaseModel]) -> str:
    lines = []
    for e in err.errors():
        loc = tuple(x for x in e["loc"] if not (isinstance(x, str) and x.startswith("function-")))
        key = ".".join(str(x) for x in loc) or "<top level>"
        value = e.get("input")
        if "api_key_env" in loc:  # a key pasted where its variable's NAME belongs is never echoed
            value = "<hidden>"
        conflict = (e.get("ctx") or {}).get("error")
        if isinstance(conflict, SettingsConflict):  # names both keys, not the whole section
            lines.append(f"{path}: {conflict.describe('.'.join(str(x) for x in loc))}")
        elif e["type"] == "extra_forbidden":
            lines.append(f"{path}: unknown key '{key}' (value {value!r}); allowed keys here: "
                         f"{_allowed(model, loc) or 'see schemas/params.py'}")
        elif e["type"] == "missing":
            lines.append(f"{path}: missing key '{key}'")
        else:
            lines.append(f"{path}: '{key}' = {value!r} is not allowed: {e['msg']}")
    return "\n".join(lines)


def duplicate_keys(node: yaml.Node, where: str = "") -> list[str]:
    """Every key given twice in one mapping of a composed YAML document, as
    ``'a.b' given twice (lines 3 and 9)``. PyYAML keeps the last value silently."""
    found: list[str] = []
    if isinstance(node, yaml.MappingNode):
        first: dict[str, int] = {}
        for key, value in node.value:
            if key.tag == "tag:yaml.org,2002:merge" or not isinstance(key, yaml.ScalarNode):
                continue  # `<<: *anchor` merges are meant to be overridden
            name = f"{where}.{key.value}" if where else key.value
            line = key.start_mark.line + 1
            if key.value in first:
                found.append(f"'{name}' given twice (lines {first[key.value]} and {line}); "
                             f"keep one (YAML would silently use the last)")
            else:
                first[key.value] = line
            found += duplicate_keys(value, name)
    elif isinstance(node, yaml.SequenceNode):
        for i, value in enumerate(node.value):
            found += duplicate_keys(value, f"{where}[{i}]")
    return found


def load_params(path: str | Path = "params.yaml") -> Params:
    """Read and validate params.yaml; raise `ParamsError` naming every bad key."""
    path = Path(path)
    if not path.exists():
        raise ParamsError(f"{path}: no params file; run from the project root or pass --params")
    try:
        text = path.read_text()
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        twice = duplicate_keys(node) if node is not None else []
        raw: Any = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ParamsError(f"{path}: not valid YAML: {exc}") from None
    if twice:
        raise ParamsError("\n".join(f"{path}: key {line}" for line in twice))
    if not isinstance(raw, dict):
        raise ParamsError(f"{path}: expected a mapping of keys at the top level, got {type(raw).__name__}")
    try:
        return Params.model_validate(raw)
    except ValidationError as err:
        raise ParamsError(_message(err, str(path), Params)) from None
