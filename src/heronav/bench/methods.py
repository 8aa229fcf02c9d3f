"""The methods of the benchmark tables, per setting, with their information sets and runs.

Every row of a table is a method with a suffix naming what it knows (DESIGN.md "Benchmark
protocol (v2)", information sets): ``-l`` the agent-centric window and the goal, ``-g`` the map
observed so far and the goal, ``-k`` the whole layout in advance; ORCA* and the geodesic
planner are ``-k`` by nature, the clairvoyant ceiling also knows the crowd's future. A learned
method has one run per training seed; a run without a checkpoint is *missing* and carries the
command that would produce it, so that nothing is left out silently and nothing is filled in.

The shipped crowd+env HERO models read the whole layout's geodesic distance field
(``goal_distance: geodesic``), so they are ``HERO-k`` (trained at 0.2 per m²); HERO-l, HERO-g
and HERO-k under the v2 information sets, trained on the protocol's density mix, are the
``configs/hero-v2-{l,g,k}-env.yaml`` runs. Beside each HERO row with a chosen run, ``HERO+``
is the same model deciding with a deeper search (:data:`SEARCH`, a decision-time variant: no
training of its own, so it has the chosen seed's run only).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from heronav.bench.runners import MethodSpec
from heronav.policies.graph_policy import DISPLAY, METHODS
from heronav.train.config import RUNS_DIR, run_dir

BASELINES: tuple[str, ...] = METHODS
"""The graph baselines of the tables (RGL, SG-D3QN, IR-RE3)."""

SEEDS: tuple[int, ...] = (0, 1, 2)
"""Training seeds of every learned method."""

SEARCH: tuple[tuple[str, int], ...] = (("search_depth", 2), ("search_width", 4))
"""HERO+'s search: two steps deep over the four best actions (``HeroPolicy`` options; chosen
on validation episodes, docs/decisions.md "HERO+")."""


@dataclass(frozen=True)
class Run:
    """One run of a method: its training seed (None: not learned) and what to evaluate, or the
    command that would produce the missing checkpoint."""

    seed: int | None
    spec: MethodSpec | None
    missing: str = ""
    chosen: bool = False
    """The seed of the method's shipped slot, chosen on validation episodes only
    (:mod:`heronav.train.choice`)."""

    @property
    def seed_label(self) -> str:
        """The seed as the tables print it: ``1``, ``1*`` when chosen, empty when not learned."""
        return "" if self.seed is None else f"{self.seed}{'*' if self.chosen else ''}"


@dataclass(frozen=True)
class Method:
    """A table row group: a method, its information suffix and its runs."""

    name: str
    suffix: str
    learned: bool
    runs: tuple[Run, ...]
    note: str = ""
    config: str = ""
    """The learned method's training config name (``configs/<config>.yaml``)."""

    @property
    def label(self) -> str:
        """``ORCA*-k``, ``HERO-k (local map)``, ``ceiling``..."""
        base = self.name if not self.suffix else f"{self.name}-{self.suffix}"
        return f"{base} ({self.note})" if self.note else base


def _hero_runs(stem: str, runs_dir: Path, kind: str = "hero") -> tuple[Run, ...]:
    """Runs of config ``configs/<stem>.yaml`` (a method of ``kind``: ``hero`` or a graph
    baseline): a trained ``best.pt`` of the seed under ``runs_dir``, else the shipped model
    (``<stem>.pt``) where it came from that seed (the weights' manifest), else missing. The
    chosen seed is that of the sweep's choice file under ``runs_dir``, else the shipped one."""
    from heronav.policies.hero_checkpoint import WEIGHTS_DIR
    from heronav.train.choice import read_choice, shipped_seed

    shipped = shipped_seed(stem)
    choice = read_choice(runs_dir, stem)
    pick = choice["chosen"] if choice is not None else shipped
    out = []
    for seed in SEEDS:
        path = run_dir(runs_dir, stem, seed) / "best.pt"
        if not path.is_file() and shipped == seed:
            path = WEIGHTS_DIR / f"{stem}.pt"
        if path.is_file():
            out.append(Run(seed, MethodSpec(kind, checkpoint=str(path)), chosen=seed == pick))
        else:
            cmd = f"heronav train --config configs/{stem}.yaml --seed {seed}"
            out.append(Run(seed, None, cmd))
    return tuple(out)


def searched(m: Method) -> Method | None:
    """``HERO+`` of a HERO row: its chosen run's model with :data:`SEARCH` (None without a
    chosen run that has a checkpoint)."""
    runs = tuple(
        Run(r.seed, replace(r.spec, options=r.spec.options + SEARCH), chosen=True)
        for r in m.runs
        if r.chosen and r.spec is not None
    )
    return Method("HERO+", m.suffix, True, runs, m.note, m.config) if runs else None


def methods(setting: str, *, table: int, runs_dir: str | Path = RUNS_DIR) -> tuple[Method, ...]:
    """The methods of ``setting`` in table ``table`` (1: every method; 2: ORCA*, RGL, HERO)."""
    runs_dir = Path(runs_dir)
    classical = (
        Method("ORCA*", "k", False, (Run(None, MethodSpec("orca")),)),
        Method("planner", "k", False, (Run(None, MethodSpec("planner")),)),
    )
    ceiling = Method("ceiling", "", False, (Run(None, MethodSpec("clairvoyant")),), "clairvoyant")

    def learned(name: str, suffix: str, stem: str, kind: str = "hero", note: str = "") -> Method:
        return Method(name, suffix, True, _hero_runs(stem, runs_dir, kind), note, stem)

    if setting in ("crowd", "dataset"):
        # the recordings are open space: the crowd models, not retrained on them (paper Table 2)
        hero = (learned("HERO", "l", "hero-l-crowd"),)
        suffixes = ("l",)
    else:
        hero = (
            learned("HERO", "k", "hero-l-env", note="local map"),
            learned("HERO", "k", "hero-g-env", note="cumulative map"),
            learned("HERO", "l", "hero-v2-l-env"),
            learned("HERO", "g", "hero-v2-g-env"),
            learned("HERO", "k", "hero-v2-k-env", note="density mix"),
        )
        suffixes = ("l", "g")
    names = ("rgl",) if table == 2 else BASELINES
    if setting == "crowd+env":
        base = tuple(learned(DISPLAY[m], s, f"{m}-{s}-env", m) for m in names for s in suffixes)
    else:  # open space: the crowd models (no map)
        base = tuple(learned(DISPLAY[m], "", f"{m}-crowd", m) for m in names)
    hero += tuple(p for p in map(searched, hero) if p is not None)
    if table == 2:
        return (classical[0], *base, *hero, ceiling)
    return (*classical, *base, *hero, ceiling)
