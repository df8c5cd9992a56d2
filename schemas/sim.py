"""params.yaml section ``imitate``: the MuJoCo scene (humanoid from the body model, the object,
ground), the trackers (open-loop PD, sampling MPC) and the imitation metrics' thresholds."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from schemas.release import RELEASE_NAMES
from schemas.section import _Section

PARTS = ("hip", "knee", "ankle", "toe", "torso", "neck", "head", "collar", "shoulder", "elbow", "wrist")


class Gain(_Section):
    kp: float = Field(gt=0)
    """Position gain (N m / rad)."""
    kd: float = Field(ge=0)
    """Velocity gain (N m s / rad)."""


def _gains() -> dict[str, Gain]:
    # the SMPL humanoid's published table (PHC / SMPLSim): hips 800/80, torso 1000/100
    table = dict(hip=800, knee=800, ankle=800, toe=500, torso=1000, neck=500, head=500, collar=500,
                 shoulder=500, elbow=500, wrist=300)
    return {part: Gain(kp=kp, kd=kp / 10) for part, kp in table.items()}


class SceneParams(_Section):
    timestep: float = Field(1 / 300, gt=0, le=1 / 30)
    """Simulation step (s); a control step (1/30 s, the release's rate) is a whole number of them."""
    body_density: float = Field(1000.0, gt=0)
    """Humanoid geoms' density (kg/m^3): their masses follow from their volumes."""
    object_density: float = Field(500.0, gt=0)
    """Object density (kg/m^3): mass = density x the volume of its collision hull(s)."""
    friction: float = Field(0.9, gt=0)
    """Sliding friction of every contact (humanoid, object, ground)."""
    collision: Literal["hull", "coacd"] = "hull"
    """Object collision: its convex hull, or a convex decomposition by coacd (the ``sim`` extra)."""
    coacd_threshold: float = Field(0.05, gt=0, le=1)
    """coacd's concavity threshold (smaller: more, tighter parts)."""
    armature: float = Field(0.02, ge=0)
    """Rotor inertia added to every hinge (kg m^2): keeps stiff PD on light limbs stable."""
    adhesion_gain: float = Field(100.0, ge=0)
    """Grip of each hand without fingers: an adhesion actuator on the wrist body pulls the
    object onto the hand through their contacts with up to this force (N) while the
    reference hand touches the object (``grip_distance``; control 1), none while it is away (0). Sized from the
    fixture's objects held in one hand, 0.06 to 1.7 kg (at most 17 N of weight): 100 N is about
    6 times that, so that friction (0.9) at a sideways contact can carry the heaviest with room
    for the hand's swing. 0 switches grip off."""
    grip_distance: float = Field(0.02, gt=0)
    """A reference hand touches the object (its grip is on) while the hand's collision sphere
    lies within this distance (m) of the object's collision hull(s) in the reference pose."""
    gains: dict[str, Gain] = Field(default_factory=_gains)
    """PD gains per body part (every part of ``PARTS``)."""

    def model_post_init(self, _context) -> None:
        missing = sorted(set(PARTS) - set(self.gains))
        unknown = sorted(set(self.gains) - set(PARTS))
        if missing or unknown:
            raise ValueError(f"imitate.scene.gains: parts missing {missing}, unknown {unknown}; expected {PARTS}")


class MPCParams(_Section):
    samples: int = Field(16, ge=1, le=4096)
    """Rollouts per control step (the nominal plan is always one of them)."""
    horizon: int = Field(15, ge=1, le=60)
    """Control steps looked ahead (1/30 s each)."""
    knots: int = Field(2, ge=1, le=60)
    """Perturbations are drawn at this many points of the horizon and linear between them
    (fewer: smoother, lower-dimensional search)."""
    noise: float = Field(0.05, gt=0)
    """Standard deviation (rad) of the PD-target perturbations sampled."""
    threads: int = Field(2, ge=1, le=256)
    """C threads of mujoco.rollout."""
    body_weight: float = Field(1.0, ge=0)
    """Cost weight of the mean squared key-body position error (m^2)."""
    object_weight: float = Field(1.0, ge=0)
    """Cost weight of the squared object position error (m^2)."""
    contact_weight: float = Field(1.0, ge=0)
    """Cost weight of the hand-to-object vector error on frames where the reference hand is
    within ``contact_distance`` of the object."""
    contact_distance: float = Field(0.1, gt=0)
    """Hand-object centre distance (m) below which a reference frame counts as in contact."""
    seed: int = 0


class ImitateParams(_Section):
    release: Literal[RELEASE_NAMES] = "InterAct"
    """The corrected clips are read from data/release/<release>."""
    raw: Path = Path("data/markers")
    """The raw clips: data/markers/<source> (before correction), same seq_id and frames."""
    clips: list[str] = Field(default_factory=lambda: [
        "behave/Date03_Sub03_boxlarge_hand_0",
        "chairs/0002_0",
        "grab/s1_mug_drink_1_0",
        "omomo/sub5_trashcan_001_0",
    ])
    """seq_ids tracked (the paper used four). The defaults are fixture clips of four sources: a
    walk up to a box, a chair, a mug picked up from a table (the scene has no table: the mug falls
    before the hand reaches it, both trackers fail), a trashcan pushed."""
    max_frames: int = Field(60, ge=2)
    """Frames tracked per clip from its start (CI: short clips)."""
    controllers: list[Literal["pd", "mpc"]] = Field(default_factory=lambda: ["pd", "mpc"])
    """Trackers run on every clip."""
    body_error_limit: float = Field(0.5, gt=0)
    """Termination: mean key-body position error (m) above this ends the episode."""
    object_error_limit: float = Field(0.5, gt=0)
    """Termination: object position error (m) above this ends the episode."""
    body_accuracy: float = Field(0.1, gt=0)
    """Per-frame accuracy: mean key-body error below this (m) ..."""
    object_accuracy: float = Field(0.2, gt=0)
    """... and object error below this (m)."""
    scene: SceneParams = Field(default_factory=SceneParams)
    mpc: MPCParams = Field(default_factory=MPCParams)
    out: Path = Path("data/imitate")
    """Folder of the PD-target sequences, per-clip results and renders."""
    metrics: Path = Path("metrics/imitate.json")
    """DVC metrics: success rates raw vs corrected, per-frame accuracy, mean errors (mm)."""
