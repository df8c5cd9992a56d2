"""The generator's sizes and training settings, as one typed preset: ``tiny`` (CPUs, CI, the
fixture release) and ``paper`` (the paper's model sizes, for a GPU).

One flat record, so that a checkpoint stores it whole (`dataclasses.asdict`) and a run is
rebuilt from it; a baseline or a variant is a `dataclasses.replace` of a preset (the 1-stage
baseline: ``one_stage=True``; p2f's x2 / x3 models: ``latent=1024`` / ``1536``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

# the object's and eta's x0-loss weights relative to the human's, per task: the paper's 0.9
# for t2i and 0.5 for o2h / h2o; a2i and p2f (not given in the paper) take t2i's
PAPER_LOSS_WEIGHTS: dict[str, float] = {"t2i": 0.9, "a2i": 0.9, "o2h": 0.5, "h2o": 0.5, "p2f": 0.9}


@dataclass(frozen=True)
class GeneratorConfig:
    # -- the denoiser (pipeline.bench.generate.denoiser.Denoiser) --
    latent: int = 64
    """Transformer width."""
    layers: int = 2
    """Transformer encoder layers."""
    heads: int = 4
    """Attention heads."""
    ff: int = 128
    """Feed-forward width."""
    dropout: float = 0.0
    """Dropout in the transformer layers (tiny: none; on a CPU the attention's dropout masks
    cost 4x the attention itself)."""
    cond_drop: float = 0.1
    """Probability that a training sample's text condition is dropped (classifier-free guidance)."""
    # -- the diffusion (pipeline.bench.generate.diffusion) --
    diffusion_steps: int = 1000
    """Timesteps of the cosine schedule the model is trained on."""
    sample_steps: int = 50
    """DDIM steps when sampling (evenly spaced over the training timesteps)."""
    guidance: float = 2.5
    """Classifier-free guidance scale on the text (t2i, a2i); 1: none."""
    # -- training (pipeline.bench.generate.train) --
    one_stage: bool = False
    """The 1-stage baseline: the model predicts the motion without eta (the contact group)."""
    object_weight: float | None = None
    """x0-loss weight of the object group relative to the human's (None: PAPER_LOSS_WEIGHTS[task])."""
    contact_weight: float | None = None
    """x0-loss weight of eta relative to the human's (None: PAPER_LOSS_WEIGHTS[task])."""
    batch_size: int = 4
    """Global batch (split evenly over the DDP processes)."""
    learning_rate: float = 1e-3
    """Adam's learning rate (constant)."""
    steps: int = 200
    """Optimiser steps."""
    task_steps: dict[str, int] = field(default_factory=dict)
    """steps of some tasks, in place of ``steps`` (`steps_for`): tasks of short samples train
    more steps in the same time."""
    checkpoint_every: int = 50
    """Steps between checkpoints (and one at the end)."""
    log_every: int = 10
    """Steps between logged losses."""

    def __post_init__(self):
        problems = [f"{f.name}={getattr(self, f.name)}" for f in fields(self)
                    if f.name in ("latent", "layers", "heads", "ff", "diffusion_steps", "batch_size", "steps",
                                  "checkpoint_every", "log_every") and getattr(self, f.name) < 1]
        if not 2 <= self.sample_steps <= self.diffusion_steps:
            problems.append(f"sample_steps={self.sample_steps} (expected 2 .. diffusion_steps={self.diffusion_steps})")
        problems += [f"task_steps[{t!r}]={n}" for t, n in self.task_steps.items() if n < 1]
        unknown = sorted(set(self.task_steps) - set(PAPER_LOSS_WEIGHTS))
        if unknown:
            problems.append(f"task_steps of tasks {unknown} (expected {list(PAPER_LOSS_WEIGHTS)})")
        if self.latent % self.heads:
            problems.append(f"latent={self.latent} (expected a multiple of heads={self.heads})")
        if not (0 <= self.dropout < 1 and 0 <= self.cond_drop <= 1):
            problems.append(f"dropout={self.dropout}, cond_drop={self.cond_drop} (expected [0, 1))")
        if problems:
            raise ValueError(f"GeneratorConfig: {', '.join(problems)}; sizes and step counts must be >= 1")

    def steps_for(self, task: str) -> int:
        """The optimiser steps of ``task``."""
        return self.task_steps.get(task, self.steps)

    def loss_weights(self, task: str) -> tuple[float, float]:
        """(object, contact) x0-loss weights relative to the human's, for ``task``."""
        if task not in PAPER_LOSS_WEIGHTS:
            raise ValueError(f"task {task!r}: expected one of {list(PAPER_LOSS_WEIGHTS)}")
        default = PAPER_LOSS_WEIGHTS[task]
        return (default if self.object_weight is None else self.object_weight,
                default if self.contact_weight is None else self.contact_weight)


# Small enough to train on the fixture release in under a minute on one CPU thread. Measured
# (train_generator with TINY on data/release/InterAct of the fixture build, one torch thread,
# the 2-core machine shared with other work, opening the split and torch's first-Adam import
# included): t2i 30 s (200 steps; 22 clips of 300 frames, the attention over 301 tokens
# dominates), a2i 35 s, o2h 30 s (400 steps), h2o 42 s (600), p2f 36 s (600); sampling a test
# split under 1 s (o2h, h2o, p2f) to 5 s (guided t2i). Two DDIM steps: this small, briefly
# trained model's samples got worse with every step more, on every task (p2f MPMPE 0.096 m at
# 2 steps, 0.124 at 50; o2h 0.439 / 0.443 at 2 / 10; t2i FID 0.12 / 0.28 at 2 / 50).
TINY = GeneratorConfig(sample_steps=2, task_steps={"o2h": 400, "h2o": 600, "p2f": 600})
# The paper's sizes: MDM's backbone (latent 512, 8 layers, 4 heads, feed-forward 1024,
# dropout 0.1, condition dropped 10 % of the time, 1000 cosine steps, guidance 2.5), the p2f
# x1 model's latent (512). Batch, learning rate and step count are MDM's training settings
# (batch 64, lr 1e-4, 600k steps); the paper does not give its own. A GPU job.
PAPER = GeneratorConfig(latent=512, layers=8, heads=4, ff=1024, dropout=0.1, cond_drop=0.1, diffusion_steps=1000,
                        sample_steps=100, guidance=2.5, batch_size=64, learning_rate=1e-4, steps=600_000,
                        checkpoint_every=5000, log_every=100)
PRESETS: dict[str, GeneratorConfig] = {"tiny": TINY, "paper": PAPER}
