"""The procedural library of SYNTHETIC whole-body interaction clips.

A `ClipSpec` is a frozen description of one clip (source, native name, subject, body,
object, action, ground-truth text, the kind of motion and its timing and placement); its
motion is a continuous function of time, so ``spec.sample(fps, root)`` gives the same
clip at any source's native frame rate (120/60/30/10 fps), and two rates agree at the
times they share. `fixture_clips(source, scale, seed)` lists the clips of the fixture
build. Bodies are posed through the public ``smplx`` package with the models found under
``body_models_root`` (the synthetic ones of `pipeline.synth.bodies`, or real ones).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from pipeline.synth.clip import SynthClip
from pipeline.synth.motion_kinds import KINDS, build
from pipeline.synth.motion_plan import Frames, Plan, body_params, evaluate, foot_miss
from pipeline.synth.motion_rig import mat_to_rotvec, rig

SOURCE_BODY_MODEL = {"grab": "smplx", "behave": "smplh", "intercap": "smplx", "chairs": "smplx",
                     "hodome": "smplx", "omomo": "smplx", "imhd": "smplh"}
ACTIONS = ("Carry", "Sit", "Swing", "Exercise", "Rotate", "Move", "Hold", "Drink", "Eat", "Play", "Adjust",
           "Lift", "Kick", "Pass", "Manipulate")
N_BETAS = 16
CHECK_FPS = 10.0  # a plan's feet are checked at this rate when it is built
MAX_FOOT_MISS_M = 0.002
SMPLH_BETAS = 10  # smplx reads only 10 shape coefficients of an SMPL-H model


@dataclass(frozen=True)
class ClipSpec:
    """One synthetic clip, fully determined by its fields.

    kind: the motion kind (see `motion_kinds.KINDS`); phases: (name, seconds) in time order,
    their sum is ``duration``; params: placement and distances, e.g. ("walk_dist", 1.5).
    betas (16,) as a tuple (SMPL-H clips leave the last 6 at zero).
    """

    source: str
    name: str
    subject: str
    gender: str
    body_model: str
    betas: tuple[float, ...]
    object: str
    action: str
    text: str
    duration: float
    kind: str
    phases: tuple[tuple[str, float], ...]
    params: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"clip {self.name}: kind {self.kind!r} not in {sorted(KINDS)}")
        if self.action not in ACTIONS:
            raise ValueError(f"clip {self.name}: action {self.action!r} not in {ACTIONS}")
        if len(self.betas) != N_BETAS:
            raise ValueError(f"clip {self.name}: betas has {len(self.betas)} values, expected {N_BETAS}")
        total = sum(d for _, d in self.phases)
        if abs(total - self.duration) > 1e-9:
            raise ValueError(f"clip {self.name}: duration {self.duration} != sum of phases {total}")

    def plan(self, body_models_root: str | Path) -> Plan:
        """The clip's motion plan (cached per clip and model root)."""
        return _plan(self, str(body_models_root))

    def n_frames(self, fps: float) -> int:
        """Frames at ``fps``: times k / fps in [0, duration)."""
        return int(np.floor(self.duration * fps - 1e-9)) + 1

    def sample_scene(self, fps: float, body_models_root: str | Path) -> SynthScene:
        """The clip at ``fps`` with its ground-truth contacts."""
        t = np.arange(self.n_frames(fps)) / fps
        frames = evaluate(self.plan(body_models_root), t)
        return scene_of(self, self.plan(body_models_root), frames, fps)

    def sample(self, fps: float, body_models_root: str | Path) -> SynthClip:
        """The clip sampled at ``fps`` frames per second."""
        return self.sample_scene(fps, body_models_root).clip


@lru_cache(maxsize=256)
def _plan(spec: ClipSpec, root: str) -> Plan:
    body = rig(root, spec.body_model, spec.gender, np.asarray(spec.betas))
    plan = build(spec.kind, body, spec.source, spec.object, spec.phases, dict(spec.params))
    if abs(plan.duration - spec.duration) > 1e-6:
        raise RuntimeError(f"clip {spec.name}: the {spec.kind} plan lasts {plan.duration} s, not {spec.duration} s")
    t = np.arange(0.0, spec.duration, 1.0 / CHECK_FPS)
    miss = foot_miss(plan, evaluate(plan, t)).max(axis=1)
    if miss.max() > MAX_FOOT_MISS_M:
        raise RuntimeError(f"clip {spec.name} ({spec.kind}): a leg cannot reach its foot at t = "
                           f"{t[np.argmax(miss)]:.2f} s ({miss.max():.3f} m short)")
    return plan


@dataclass(frozen=True)
class SynthScene:
    """A sampled clip with the ground truth that is not part of `SynthClip`.

    holding (T,2) bool: left/right hand holds the object; planted (T,2) bool: left/right
    foot planted on the ground; seated (T,) bool: the body sits on the object;
    contact_normal (T,3): in the object's template frame, the direction from the body into
    the object where they touch (the right, else left, holding hand's palm normal; down
    into the seat when seated; zero without contact); support: the table the object
    stands on, (name, rotation (3,) axis-angle, translation (3,)) of its centred template in
    the world, or None.
    """

    clip: SynthClip
    holding: np.ndarray
    planted: np.ndarray
    seated: np.ndarray
    contact_normal: np.ndarray
    support: tuple[str, np.ndarray, np.ndarray] | None


def scene_of(spec: ClipSpec, plan: Plan, frames: Frames, fps: float) -> SynthScene:
    """The `SynthScene` of ``spec``'s ``plan`` sampled as ``frames`` at ``fps``."""
    params = body_params(frames)
    clip = SynthClip(
        name=spec.name, subject=spec.subject, gender=spec.gender, body_model=spec.body_model,
        betas=np.asarray(spec.betas, float), fps=float(fps), transl=frames.transl,
        global_orient=params["global_orient"], body_pose=params["body_pose"],
        left_hand_pose=params["left_hand_pose"], right_hand_pose=params["right_hand_pose"],
        object_name=spec.object, object_rotation=mat_to_rotvec(frames.obj_rot),
        object_translation=frames.obj_pos, text=spec.text, action=spec.action)
    support = None
    if plan.support is not None:
        name, rot, pos = plan.support
        support = (name, mat_to_rotvec(rot), np.asarray(pos, float))
    return SynthScene(clip=clip, holding=frames.holding, planted=frames.planted, seated=frames.seated,
                      contact_normal=frames.grip_normal, support=support)


# ---------------------------------------------------------------- the fixture library

# Readable object names for the texts.
OBJECT_WORDS = {
    "mug": "mug", "cubesmall": "small cube", "apple": "apple", "wineglass": "wine glass",
    "waterbottle": "water bottle", "boxlarge": "large box", "boxsmall": "small box", "boxmedium": "box",
    "chairwood": "wooden chair", "stool": "stool", "yogaball": "yoga ball", "basketball": "basketball",
    "suitcase": "suitcase", "backpack": "backpack", "trashbin": "trash bin", "01": "suitcase",
    "03": "football", "05": "racket", "07": "chair", "08": "bottle", "09": "cup", "10": "stool",
    "17": "office chair", "24": "armchair", "46": "stool", "baseball": "baseball bat", "chair": "chair",
    "dumbbell": "dumbbell", "box": "box", "largebox": "large box", "smallbox": "small box",
    "trashcan": "trash can", "plasticbox": "plastic box", "tennis": "tennis racket",
    "kettlebell": "kettlebell", "toolbox": "toolbox",
}

# Per kind: the phase sequence (name, (low, high) seconds) and the text. Optional entries
# (approach, walk, turn, lean, standup) are switched by the template's flags; entries with
# a repeat count are rep blocks.
_WALK_SPEED = (0.6, 0.85)  # m/s
TIMES = {2: "twice", 3: "three times", 4: "four times"}
NUMBERS = {3: "three", 4: "four", 5: "five"}


@dataclass(frozen=True)
class _Template:
    kind: str
    obj: str
    action: str
    name: str  # format string: {subject}, {k}
    subject: int  # index into the source's SUBJECTS, for the first repeat
    flags: tuple[str, ...] = ()


# Subjects (id, gender) per source, named as the sources name them; genders as the sources
# give them (GRAB, BEHAVE, InterCap), neutral where the source fits a neutral body.
_M, _F, _N = "male", "female", "neutral"
SUBJECTS: dict[str, list[tuple[str, str]]] = {
    "grab": [("s1", _M), ("s2", _M), ("s3", _F), ("s4", _F), ("s5", _F), ("s6", _F), ("s7", _F), ("s8", _M),
             ("s9", _M), ("s10", _M)],
    "behave": [(f"Sub{k:02d}", _M if k <= 5 else _F) for k in range(1, 9)],
    # no 09: its gender is disputed and the native writer writes no clip as it (native/intercap.py)
    "intercap": [(f"{k:02d}", _M if k in (1, 2, 4, 5, 10) else _F) for k in range(1, 11) if k != 9],
    "chairs": [(f"chairs_sub{k:02d}", _N) for k in range(1, 11)],
    "hodome": [(f"subject{k:02d}", _N) for k in range(1, 11)],
    "omomo": [(f"sub{k}", _M if k % 3 else _F) for k in range(1, 18)],
    "imhd": [(name, _N) for name in ("zhaochf", "lixc", "wangzy", "chenjy", "liuyh", "sunqi")],
}


def _subject_betas(rng: np.random.Generator, body_model: str) -> tuple[float, ...]:
    betas = np.concatenate([rng.normal(0.0, 0.9, 3), rng.normal(0.0, 0.4, N_BETAS - 3)]).clip(-2.2, 2.2)
    if body_model == "smplh":
        betas[SMPLH_BETAS:] = 0.0
    return tuple(float(round(b, 4)) for b in betas)


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(round(rng.uniform(lo, hi), 2))


def _phases_and_params(t: _Template, rng: np.random.Generator) -> tuple[list, dict, str]:
    """Phase sequence, placement params and the text of one clip of template ``t``."""
    word = OBJECT_WORDS.get(t.obj, t.obj)
    p = {"psi": _u(rng, -np.pi, np.pi), "x": _u(rng, -0.5, 0.5), "z": _u(rng, -0.5, 0.5)}
    ph: list[tuple[str, float]] = [("stand", _u(rng, 0.4, 0.8))]

    def walk(key: str, phase: str, lo: float, hi: float) -> None:
        dist = _u(rng, lo, hi)
        p[key] = dist
        ph.append((phase, round(dist / rng.uniform(*_WALK_SPEED), 2)))

    if t.kind in ("carry", "lift", "carry_handle"):
        if "approach" in t.flags:
            walk("approach_dist", "approach", 0.8, 1.8)
        ph += [("crouch", _u(rng, 1.0, 1.3)), ("grip", 0.3), ("lift", _u(rng, 1.0, 1.3)), ("settle", 0.3)]
        if t.kind != "lift":
            walk("walk_dist", "walk", 1.2, 2.4)
        else:
            ph[-1] = ("settle", _u(rng, 1.0, 1.8))
        turn = "turn" in t.flags
        if turn:
            p["turn"] = float(rng.choice([-1.0, 1.0]) * round(rng.uniform(0.8, 1.6), 2))
            ph.append(("turn", _u(rng, 1.2, 1.6)))
        ph += [("settle", 0.3), ("putdown", _u(rng, 1.0, 1.3)), ("grip", 0.3), ("release", _u(rng, 0.8, 1.1)),
               ("end", _u(rng, 0.4, 0.8))]
        if t.kind == "carry_handle":
            grab = "picks it up by the handle" if "approach" in t.flags else f"picks up the {word} by the handle"
        else:
            grab = "lifts it with both hands" if "approach" in t.flags else f"lifts the {word} with both hands"
        lead = f"A person walks to the {word} and {grab}" if "approach" in t.flags else f"A person {grab}"
        if t.kind == "lift":
            text = f"{lead}, holds it in front of the body and puts it back down."
        else:
            way = (", turns left" if p["turn"] > 0 else ", turns right") if turn else ""
            text = f"{lead}, carries it forward{way} and puts it down."
    elif t.kind == "push":
        walk("walk_dist", "walk", 0.8, 1.6)
        walk_phase = ph.pop()
        ph += [("reach", _u(rng, 1.0, 1.3)), ("grip", 0.3), walk_phase, ("settle", 0.3), ("grip", 0.3),
               ("release", _u(rng, 0.8, 1.1)), ("end", _u(rng, 0.4, 0.8))]
        text = f"A person puts both hands on the {word} and pushes it forward across the floor."
    elif t.kind == "sit":
        walk("approach_dist", "approach", 0.8, 1.6)
        ph += [("turn", _u(rng, 1.6, 2.0)), ("settle", 0.3), ("sitdown", _u(rng, 1.5, 1.9)),
               ("sitting", _u(rng, 1.0, 2.0))]
        if "lean" in t.flags:
            ph.append(("lean", _u(rng, 1.2, 1.8)))
        ph += [("standup", _u(rng, 1.5, 1.9)), ("end", _u(rng, 0.4, 0.8))]
        lean = ", leans back" if "lean" in t.flags else ""
        text = f"A person walks to the {word}, turns around, sits down on it{lean} and stands up again."
    elif t.kind == "kick":
        walk("approach_dist", "approach", 0.8, 1.6)
        p["roll_dist"] = _u(rng, 1.5, 3.0)
        ph += [("settle", 0.4), ("kick", _u(rng, 1.1, 1.4)), ("end", _u(rng, 1.2, 2.0))]
        text = f"A person walks up to the {word} and kicks it forward with the right foot."
    elif t.kind == "swing":
        reps = int(rng.integers(2, 4))
        for _ in range(reps):
            ph += [("backswing", _u(rng, 0.6, 0.9)), ("hit", _u(rng, 0.22, 0.3)), ("follow", _u(rng, 0.3, 0.45)),
                   ("settle", 0.3), ("recover", _u(rng, 0.8, 1.1))]
        ph.append(("end", _u(rng, 0.4, 0.8)))
        text = f"A person swings the {word} with the right hand {TIMES[reps]}."
    elif t.kind == "exercise":
        reps = int(rng.integers(3, 5))
        for _ in range(reps):
            ph += [("up", _u(rng, 0.8, 1.1)), ("top", 0.3), ("down", _u(rng, 0.8, 1.1)), ("bottom", 0.2)]
        ph.append(("end", _u(rng, 0.4, 0.8)))
        text = f"A person does {NUMBERS[reps]} arm curls with the {word} in the right hand."
    else:  # table top
        ph += [("reach", _u(rng, 0.9, 1.2)), ("grip", 0.3), ("lift", _u(rng, 0.7, 0.9)), ("use", _u(rng, 0.8, 1.1)),
               ("hold", _u(rng, 0.6, 1.2)), ("use", _u(rng, 0.8, 1.1)), ("putdown", _u(rng, 0.7, 0.9)),
               ("grip", 0.3), ("release", _u(rng, 0.8, 1.0)), ("end", _u(rng, 0.4, 0.8))]
        verb = {"drink": "lifts it to the mouth and drinks from it",
                "tabletop_lift": "lifts it and turns it to look at it",
                "tabletop_pass": "holds it out in front as if handing it over"}[t.kind]
        text = f"A person at a table picks up the {word} with the right hand, {verb}, then puts it back."
    return ph, p, text


_TEMPLATES: dict[str, list[_Template]] = {
    "grab": [
        _Template("drink", "mug", "Drink", "mug_drink_{k}", 0),
        _Template("tabletop_lift", "cubesmall", "Lift", "cubesmall_lift_{k}", 2),
        _Template("tabletop_pass", "apple", "Pass", "apple_pass_{k}", 7),
    ],
    "behave": [
        _Template("carry", "boxlarge", "Carry", "Date03_{subject}_boxlarge_hand", 2, ("approach",)),
        _Template("sit", "chairwood", "Sit", "Date03_{subject}_chairwood_sit", 5),
        _Template("kick", "yogaball", "Kick", "Date04_{subject}_yogaball_play", 4),
    ],
    "intercap": [
        _Template("carry_handle", "01", "Carry", "{subject}/01/Seg_{k}", 0),
        _Template("swing", "05", "Swing", "{subject}/05/Seg_{k}", 2),
        _Template("sit", "10", "Sit", "{subject}/10/Seg_{k}", 1),
    ],
    "chairs": [
        _Template("sit", "17", "Sit", "{k:04d}", 0, ("lean",)),
        _Template("sit", "24", "Sit", "{k:04d}", 1),
    ],
    "hodome": [
        _Template("swing", "baseball", "Swing", "{subject}_baseball", 0),
        _Template("sit", "chair", "Sit", "{subject}_chair", 1),
        _Template("carry_handle", "suitcase", "Carry", "{subject}_suitcase", 2, ("approach",)),
    ],
    "omomo": [
        _Template("carry", "largebox", "Carry", "{subject}_largebox_{k:03d}", 2, ("turn",)),
        _Template("push", "trashcan", "Move", "{subject}_trashcan_{k:03d}", 4),
        _Template("lift", "smallbox", "Lift", "{subject}_smallbox_{k:03d}", 15),
    ],
    "imhd": [
        _Template("swing", "tennis", "Swing", "20230825/tennis/{subject}_tennis_{k:02d}", 0),
        _Template("exercise", "dumbbell", "Exercise", "20230827/dumbbell/{subject}_dumbbell_{k:02d}", 1),
        _Template("carry_handle", "suitcase", "Carry", "20230912/suitcase/{subject}_suitcase_{k:02d}", 0),
    ],
}
SOURCES = tuple(_TEMPLATES)


def fixture_clips(source: str, scale: int = 1, seed: int = 0) -> list[ClipSpec]:
    """The clips of ``source`` in the fixture build: each of its templates ``scale`` times,
    each repeat with the next subject of the source (body shape drawn per subject) and
    fresh placement and timing, all drawn from ``seed``."""
    if source not in _TEMPLATES:
        raise KeyError(f"unknown source {source!r}: expected one of {SOURCES}")
    if scale < 1:
        raise ValueError(f"fixture scale must be >= 1, got {scale}")
    body_model = SOURCE_BODY_MODEL[source]
    clips, seen = [], set()
    for rep in range(scale):
        for i, t in enumerate(_TEMPLATES[source]):
            rng = np.random.default_rng([seed, SOURCES.index(source), i, rep])
            pool = SUBJECTS[source]
            subject, gender = pool[(t.subject + rep) % len(pool)]
            k = rep + 1 if source != "chairs" else 10 * rep + i + 1
            betas = _subject_betas(np.random.default_rng([seed, zlib.crc32(f"{source}/{subject}".encode())]),
                                   body_model)
            phases, params, text = _phases_and_params(t, rng)
            name = t.name.format(subject=subject, k=k)
            if name in seen:  # a subject's second clip of a template
                name = f"{name}_{rep + 1}"
            seen.add(name)
            clips.append(ClipSpec(
                source=source, name=name, subject=subject, gender=gender,
                body_model=body_model, betas=betas, object=t.obj, action=t.action, text=text,
                duration=sum(d for _, d in phases), kind=t.kind, phases=tuple(phases),
                params=tuple(sorted(params.items()))))
    return clips

