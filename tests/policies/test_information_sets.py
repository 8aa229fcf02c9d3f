"""The benchmark's information sets, enforced by what the policies read (DESIGN.md "Benchmark
protocol (v2)"): an -l HERO's inputs and choice do not depend on the layout beyond its 6.4 m
window, a -g HERO's not on cells it has never observed; a -k HERO's do."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from heronav.geometry import cell_centres, world_to_cell
from heronav.layouts import FLOOR, Layout, build_layout, category_id, goal_distance_field
from heronav.policies import GeodesicOrca, OrcaStar, make_policy
from heronav.policies.clairvoyant import ClairvoyantExpert
from heronav.policies.hero_config import INFORMATION_SETS, display_name, information_set
from heronav.policies.hero_net import HeroNetConfig
from heronav.policies.lookahead import HeroConfig, HeroModel, HeroPolicy
from heronav.sim import EnvConfig, Simulator, WorldState

HOUSE = "procthor/houses_20/house_3"
LOCAL = EnvConfig(scenario={"layouts": [HOUSE], "n_humans": 4, "max_humans": 8})
CUMULATIVE = LOCAL.replace(observation={"cumulative_map": True})
SMALL = HeroNetConfig(social_width=16, feature_width=16, map_embed=4, map_reduce=4)
BLOCK = category_id("bed")  # a free-standing obstacle: its own polygon, no other one changes
HALF_WINDOW_M = LOCAL.observation.window_m / 2


def _policy(env: EnvConfig, **hero) -> HeroPolicy:
    torch.manual_seed(0)
    return HeroPolicy(HeroModel(HeroConfig(net=SMALL, **hero), env), env)


def _start(env: EnvConfig, seed: int = 3) -> tuple[Simulator, WorldState, np.random.Generator]:
    sim = Simulator(env, 1)
    st = sim.new_state()
    rng = np.random.default_rng(seed)
    sim.reset_env(st, 0, rng, layout=0)
    return sim, st, rng


def _edited(lay: Layout, cells: np.ndarray) -> Layout:
    """``lay`` with the floor cells of the bool mask ``cells`` turned into an obstacle."""
    sem = lay.semantic.copy()
    sem[cells & (sem == FLOOR)] = BLOCK
    out = build_layout(
        name=f"{lay.name} edited",
        source=lay.source,
        semantic=sem,
        origin_m=lay.origin_m,
        resolution_m=lay.resolution_m,
        rooms=lay.rooms,
        room_types=lay.room_types,
    )
    assert out.shape == lay.shape and np.array_equal(out.origin_m, lay.origin_m)
    return out


def _isolated(lay: Layout, cells: np.ndarray, gap: int = 3) -> np.ndarray:
    """The cells of ``cells`` whose ``gap``-cell neighbourhood is all floor: a block there
    touches no other obstacle, so no existing polygon changes."""
    floor = lay.semantic == FLOOR
    ok = floor.copy()
    for dr in range(-gap, gap + 1):
        for dc in range(-gap, gap + 1):
            ok &= np.roll(floor, (dr, dc), axis=(0, 1))
    return cells & ok


def _sim_with(env: EnvConfig, lay: Layout, monkeypatch, tmp_path) -> Simulator:
    """A simulator of ``env`` on the edited layout (its ORCA obstacles cached in ``tmp_path``,
    not in the user's layout cache)."""
    monkeypatch.setenv("HERONAV_CACHE", str(tmp_path))
    return Simulator(env, 1, layouts=[lay])


def _inputs(pol: HeroPolicy, sim: Simulator, st: WorldState) -> dict[str, np.ndarray]:
    """Everything the value network is fed at one decision, the lookahead's rewards and the
    chosen action."""
    o = pol.observe(sim, st)
    step = pol.lookahead(sim, st, o)
    cand = pol.candidates(st, o, step)
    out = {f"current.{k}": v for k, v in vars(o.current).items()}
    out |= {f"candidate.{k}": v for k, v in vars(cand).items()}
    out |= {"reward": step.reward, "outcome": step.outcome, "obstacle_hit": step.obstacle_hit}
    out["action"] = pol.act(sim, st, observed=o)
    return {k: np.asarray(v.numpy() if torch.is_tensor(v) else v) for k, v in out.items()}


def _differing(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> list[str]:
    assert a.keys() == b.keys()
    return [k for k in a if not np.array_equal(a[k], b[k])]


def _cheb_m(lay: Layout, xy: np.ndarray) -> np.ndarray:
    """``(H, W)`` Chebyshev distance (m) of every cell centre from ``xy``."""
    rr, cc = np.indices(lay.shape)
    c = cell_centres(np.stack((rr, cc), -1).reshape(-1, 2), lay.origin_m, lay.resolution_m)
    return np.abs(c - xy).max(axis=1).reshape(lay.shape)


# ------------------------------------------------------------------------------- labels


def test_information_set_of_every_config():
    # (map source, next map, goal distance): in layouts, in open space (no layout beyond the
    # window to know, so only what the map channel and the goal distance remember decides)
    cases = [
        ("local", "observed", "euclidean", "l", "l"),
        ("local", "learned", "euclidean", "l", "l"),
        ("none", "exact", "euclidean", "l", "l"),
        ("local", "exact", "euclidean", "k", "l"),  # the known map's ring beyond the window
        ("cumulative", "exact", "euclidean", "g", "g"),
        ("cumulative", "exact", "observed_geodesic", "g", "g"),
        ("local", "observed", "observed_geodesic", "g", "g"),
        ("cumulative", "exact", "geodesic", "k", "g"),
        ("local", "learned", "geodesic", "k", "l"),
    ]
    for src, nxt, gd, in_layouts, open_space in cases:
        cfg = HeroConfig(map_source=src, next_map=nxt, goal_distance=gd)
        assert information_set(cfg) == in_layouts, (src, nxt, gd)
        assert information_set(cfg, layouts=False) == open_space, (src, nxt, gd)
        assert {in_layouts, open_space} <= set(INFORMATION_SETS)
    assert display_name(HeroConfig(next_map="observed")) == "HERO-l"
    assert display_name(HeroConfig(map_source="cumulative")) == "HERO-g"
    assert display_name(HeroConfig(goal_distance="geodesic")) == "HERO-k"
    k_cum = HeroConfig(map_source="cumulative", goal_distance="geodesic")
    assert display_name(k_cum) == "HERO-k (cumulative map)"


def test_policy_labels_follow_the_scenario():
    pol = _policy(LOCAL, next_map="observed")
    assert (pol.information, pol.display_name) == ("l", "HERO-l")
    crowd = LOCAL.replace(scenario={"kind": "crowd", "layouts": []})
    pol = _policy(crowd)  # next_map exact: in open space there is nothing beyond the window
    assert (pol.information, pol.display_name) == ("l", "HERO-l")
    assert _policy(LOCAL).information == "k"
    with pytest.raises(ValueError, match="cumulative_map"):
        _policy(LOCAL, goal_distance="observed_geodesic")


def test_orca_star_and_the_planner_are_k_and_the_clairvoyant_robot_the_ceiling():
    orca, planner = make_policy("orca"), make_policy("planner")
    assert isinstance(orca, OrcaStar) and isinstance(planner, GeodesicOrca)
    assert (orca.information, orca.display_name) == ("k", "ORCA*-k")
    assert (planner.information, planner.display_name) == ("k", "planner-k")
    assert make_policy("orca", responsibility=0.5).display_name == "ORCA-k"
    expert = ClairvoyantExpert(planner)
    assert expert.information == "clairvoyant" and expert.information not in INFORMATION_SETS
    assert "ceiling" in expert.display_name


# ------------------------------------------------------------------------------- -l


def test_local_inputs_ignore_the_layout_beyond_the_window(monkeypatch, tmp_path):
    """A band of obstacles just outside the 6.4 m window (inside the map window's ring) and a
    block 5 m away: the -l configs see neither; ``next_map: exact`` (-k) sees the band."""
    sim, st, _ = _start(LOCAL)
    lay = sim.layout(0)
    p = st.robot_pos[0]
    d = _cheb_m(lay, p)
    band = (d > HALF_WINDOW_M + 0.06) & (d < HALF_WINDOW_M + 0.35)
    far = (d > 4.8) & (d < 5.6)
    edit = _isolated(lay, band | far, gap=1)
    assert edit[band].sum() > 100 and edit[far].sum() > 100
    other = _sim_with(LOCAL, _edited(lay, edit), monkeypatch, tmp_path)
    assert len(other.segments) > len(sim.segments)
    for hero in ({"next_map": "observed"}, {"next_map": "learned"}):
        a, b = _policy(LOCAL, **hero), _policy(LOCAL, **hero)
        assert a.information == "l"
        assert _differing(_inputs(a, sim, st), _inputs(b, other, st)) == [], hero
    # The test can fail: the known map's ring (next_map exact, -k) shows the band.
    a, b = _policy(LOCAL), _policy(LOCAL)
    assert a.information == "k"
    diff = _differing(_inputs(a, sim, st), _inputs(b, other, st))
    assert "current.maps" in diff and "candidate.maps" in diff


def test_observed_ring_is_the_exact_window_with_the_ring_unknown():
    sim, st, _ = _start(LOCAL)
    exact = _policy(LOCAL).observe(sim, st).window
    seen = _policy(LOCAL, next_map="observed").observe(sim, st)
    assert exact is not None and seen.window is not None
    p = 1
    assert np.array_equal(seen.window[..., p:-p, p:-p], exact[..., p:-p, p:-p])
    ring = np.ones(exact.shape[-2:], bool)
    ring[p:-p, p:-p] = False
    assert not seen.window[..., ring].any() and exact[..., ring].any()
    assert torch.equal(seen.net_maps, torch.from_numpy(seen.window))


# ------------------------------------------------------------------------------- -g


def _far_goal(lay: Layout, st: WorldState) -> None:
    """Move the goal to a free pose at least 6 m from the robot (so the episode's first steps
    leave the path to it partly unobserved)."""
    clear = lay.clearance_m() >= 0.45
    rc = np.argwhere(clear)
    xy = cell_centres(rc, lay.origin_m, lay.resolution_m)
    far = np.linalg.norm(xy - st.robot_pos[0], axis=1) > 6.0
    assert far.any()
    st.robot_goal[0] = xy[np.flatnonzero(far)[len(np.flatnonzero(far)) // 2]]


def _unobserved_path_block(lay: Layout, st: WorldState, explored: np.ndarray) -> np.ndarray:
    """A 0.8 m block on the whole layout's geodesic from the robot to its goal, in fine cells
    whose coarse cells were never observed (``explored``: the fine mask of observed cells)."""
    field = goal_distance_field(lay, st.robot_goal[0], LOCAL.robot.radius_m)
    # Walk down the field from the robot: the path's cells.
    rc = world_to_cell(st.robot_pos[0][None], lay.origin_m, lay.resolution_m)[0]
    path = [tuple(rc)]
    h, w = field.shape
    while field[path[-1]] > 0.3:
        r, c = path[-1]
        nb = [(r + i, c + j) for i in (-1, 0, 1) for j in (-1, 0, 1) if i or j]
        nb = [q for q in nb if 0 <= q[0] < h and 0 <= q[1] < w]
        path.append(min(nb, key=lambda q: field[q]))
    path_rc = np.array(path)
    unseen = ~explored[path_rc[:, 0], path_rc[:, 1]]
    goal_rc = world_to_cell(st.robot_goal[0][None], lay.origin_m, lay.resolution_m)[0]
    away = np.abs(path_rc - goal_rc).max(axis=1) > 30  # not on the goal (1.5 m)
    cand = path_rc[unseen & away]
    assert len(cand), "the path never leaves the observed cells"
    r, c = cand[len(cand) // 2]
    block = np.zeros(lay.shape, bool)
    block[max(r - 8, 0) : r + 8, max(c - 8, 0) : c + 8] = True
    return block & ~explored


def test_cumulative_inputs_ignore_cells_never_observed(monkeypatch, tmp_path):
    """A -g HERO (cumulative map, observed geodesic distance) acts a few steps; a block on the
    goal's geodesic in cells it never observed changes none of its inputs at any step, while a
    -k HERO (whole-layout geodesic) sees it."""
    sim, st, rng = _start(CUMULATIVE)
    lay = sim.layout(0)
    _far_goal(lay, st)
    g = {"map_source": "cumulative", "goal_distance": "observed_geodesic"}
    run = _policy(CUMULATIVE, **g)
    states = []
    for _ in range(4):
        states.append(st.copy())
        act = run.act(sim, st)
        st, _ = sim.step(st, run.table[act], [rng])
    cm = run.observer(sim).cumulative(0)
    assert cm is not None
    seen = cm.observed_layout().semantic != FLOOR
    k = cm.k
    coarse = cm.explored[cm.pad :, cm.pad :]
    explored = np.repeat(np.repeat(coarse, k, 0), k, 1)[: lay.shape[0], : lay.shape[1]]
    assert np.array_equal(seen, explored & (lay.semantic != FLOOR))
    block = _isolated(lay, _unobserved_path_block(lay, states[-1], explored), gap=2)
    assert block.sum() > 20
    other = _sim_with(CUMULATIVE, _edited(lay, block), monkeypatch, tmp_path)
    for hero in (g, {"map_source": "cumulative"}):
        a, b = _policy(CUMULATIVE, **hero), _policy(CUMULATIVE, **hero)
        assert a.information == "g"
        for s in states:
            diff = _differing(_inputs(a, sim, s), _inputs(b, other, s))
            assert diff == [], (hero, int(s.t[0]), diff)
    # The test can fail: the whole layout's geodesic (-k) goes round the block.
    hero = {"map_source": "cumulative", "goal_distance": "geodesic"}
    a, b = _policy(CUMULATIVE, **hero), _policy(CUMULATIVE, **hero)
    assert a.information == "k"
    diff = _differing(_inputs(a, sim, states[-1]), _inputs(b, other, states[-1]))
    assert "current.robot" in diff and "candidate.robot" in diff


def test_observed_geodesic_is_the_field_of_the_observed_map_recomputed_when_it_grows(
    monkeypatch,
):
    import heronav.policies.lookahead as lookahead

    calls = []
    real = lookahead.goal_distance_field

    def counted(layout, goal, radius):
        calls.append(layout)
        return real(layout, goal, radius)

    monkeypatch.setattr(lookahead, "goal_distance_field", counted)
    sim, st, _ = _start(CUMULATIVE)
    pol = _policy(CUMULATIVE, map_source="cumulative", goal_distance="observed_geodesic")
    o = pol.observe(sim, st)
    cm = pol.observer(sim).cumulative(0)
    assert cm is not None and len(calls) == 1 and calls[0] is cm.observed_layout()
    field = real(cm.observed_layout(), st.robot_goal[0], CUMULATIVE.robot.radius_m)
    rc = world_to_cell(st.robot_pos[0][None], cm.layout.origin_m, cm.layout.resolution_m)[0]
    assert np.isclose(o.current.robot[0, 0, 0].item(), field[rc[0], rc[1]], atol=1e-4)
    pol.candidates(st, o, pol.lookahead(sim, st, o))
    assert len(calls) == 1
    st.t[0] = 1  # a step later at the same pose: nothing new observed, the cached field
    pol.observe(sim, st)
    assert len(calls) == 1
    rev = cm.revision
    st.robot_pos[0, 0] += 0.5  # 0.5 m on: new coarse cells come into view
    pol.observe(sim, st)
    assert cm.revision > rev and len(calls) == 2 and calls[1] is cm.observed_layout()
