"""One gradient step of a graph baseline (RGL, SG-D3QN, IR-RE3) in the shared trainer.

The value or Q network (with the map encoder) is fitted on a replay batch: in imitation to
the demonstrations' discounted returns (``V(s)`` for RGL; for the Q methods ``Q(s, a)`` of
the demonstrated action, the nearest of the action set, with DQfD's large-margin loss
:func:`margin_loss` over the other actions), in RL to n-step TD targets whose
bootstrap is the method's own (:func:`heronav.policies.rgl.bootstrap`: the target network's
value; :func:`heronav.policies.sg_d3qn.bootstrap`: double DQN), IR-RE3 adding its intrinsic
reward to the target (:func:`heronav.policies.ir_re3.intrinsic_reward`). The state predictor is
fitted in the same step, on its own optimiser, to the pedestrians of the next record: their
positions (in the frame of the record's robot) and velocities, for the pedestrians visible in
both (RGL's state predictor training, ``../notes/baselines.md`` 4.2).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F


def graph_update(tr: Any, phase: str, idx: np.ndarray) -> float:
    """One step of :class:`heronav.train.trainer.Trainer` on records ``idx``; returns the
    value loss."""
    from heronav.policies import ir_re3, rgl, sg_d3qn

    buf, model, cfg, dev = tr.buffer, tr.model, tr.cfg.graph, tr.device
    b = _to(buf.batch(idx), dev)
    mf = model.encode_map(b["maps"], b["goal_rel"])
    out = model.evaluate(b["robot"], b["humans"], b["mask"], mf)
    if cfg.q_learning:
        pred = out.gather(1, torch.from_numpy(buf.action[idx]).to(dev)[:, None])[:, 0]
    else:
        pred = out
    if phase == "il":
        y = torch.from_numpy(buf.ret[idx]).to(dev)
    else:
        nb = _to(buf.batch(buf.n_idx[idx]), dev)
        with torch.no_grad():
            boot = (sg_d3qn if cfg.q_learning else rgl).bootstrap(model, tr.target, nb)
            ret, disc = (torch.from_numpy(a).to(dev) for a in (buf.n_ret[idx], buf.n_disc[idx]))
            y = ret + disc * boot
            if cfg.method == "ir-re3":
                y = y + ir_re3.intrinsic_reward(
                    model.encoder, nb, k=cfg.intrinsic_k, beta=cfg.intrinsic_beta
                )
    loss = F.mse_loss(pred, y.to(pred.dtype))
    total = loss
    if phase == "il" and cfg.q_learning:
        demo = torch.from_numpy(buf.action[idx]).to(dev)
        total = loss + margin_loss(out, demo, cfg.il_margin)
    tr.opt.zero_grad(set_to_none=True)
    total.backward()
    if tr.cfg.rl.grad_clip > 0:
        torch.nn.utils.clip_grad_norm_(model.value_params(), tr.cfg.rl.grad_clip, foreach=True)
    tr.opt.step()
    predictor_step(tr, idx)
    return float(loss.detach())


def _to(batch: dict[str, Any], device: torch.device | None) -> dict[str, Any]:
    """A replay batch on ``device`` (as it is on the CPU or with None)."""
    if device is None or device.type == "cpu":
        return batch
    return {k: None if v is None else v.to(device) for k, v in batch.items()}


def margin_loss(q: torch.Tensor, demo: torch.Tensor, margin: float) -> torch.Tensor:
    """DQfD's large-margin loss (Hester et al. 2018, Eq. 2) on the demonstrated actions:
    ``mean(max_a [Q(s, a) + l(a_E, a)] - Q(s, a_E))``, ``l = margin`` for ``a != a_E`` and 0 for
    ``a_E``. Fitting ``Q(s, a_E)`` alone to the returns leaves the other actions' values at
    their initialisation, and the greedy policy after the warm start would follow them
    (docs/decisions.md "Baseline training")."""
    bonus = torch.full_like(q, margin)
    bonus.scatter_(1, demo[:, None], 0.0)
    q_demo = q.gather(1, demo[:, None])[:, 0]
    return ((q + bonus).amax(dim=1) - q_demo).mean()


def predictor_loss(
    model: Any, buf: Any, idx: np.ndarray, device: torch.device | None = None
) -> torch.Tensor | None:
    """Mean squared error of the predicted next pedestrian states (position in the frame of
    the record's robot, velocity) over the pedestrians visible in a record and in the one
    after it; None where no record of ``idx`` has a stored successor."""
    nxt = buf.nxt[idx]
    ok = (nxt >= 0) & buf.has_tr[idx]
    ok &= buf.gen[np.maximum(nxt, 0)] == buf.nxt_gen[idx]
    if not ok.any():
        return None
    keep = buf.slots(idx[ok], nxt[ok])  # the same slots in both: pedestrian by pedestrian
    src, dst = _to(buf.batch(idx[ok], keep), device), _to(buf.batch(nxt[ok], keep), device)
    shift = (dst["pos"] - src["pos"]).to(torch.float32)[:, None]
    target = torch.cat((dst["humans"][..., :2] + shift, dst["humans"][..., 2:4]), dim=-1)
    both = src["mask"] & dst["mask"]
    if not bool(both.any()):
        return None
    pred = model.predict_humans(src["robot"], src["humans"], src["mask"])[..., :4]
    return F.mse_loss(pred[both], target[both])


def predictor_step(tr: Any, idx: np.ndarray) -> None:
    """Fit the state predictor on the records ``idx`` (one Adam step)."""
    loss = predictor_loss(tr.model, tr.buffer, idx, tr.device)
    if loss is None:
        return
    tr.pred_opt.zero_grad(set_to_none=True)
    loss.backward()
    tr.pred_opt.step()
