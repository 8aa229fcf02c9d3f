"""One gradient step of a graph baseline (RGL, SG-D3QN, IR-RE3) in the shared trainer.

The value or Q network (with the map encoder) is fitted on a replay batch: in imitation to
the demonstrations' discounted returns (``V(s)`` for RGL; ``Q(s, a)`` of the demonstrated
action, the nearest of the action set, for the Q methods), in RL to n-step TD targets whose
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

    buf, model, cfg = tr.buffer, tr.model, tr.cfg.graph
    b = buf.batch(idx)
    mf = model.encode_map(b["maps"], b["goal_rel"])
    out = model.evaluate(b["robot"], b["humans"], b["mask"], mf)
    if cfg.q_learning:
        pred = out.gather(1, torch.from_numpy(buf.action[idx])[:, None])[:, 0]
    else:
        pred = out
    if phase == "il":
        y = torch.from_numpy(buf.ret[idx])
    else:
        nb = buf.batch(buf.n_idx[idx])
        with torch.no_grad():
            boot = (sg_d3qn if cfg.q_learning else rgl).bootstrap(model, tr.target, nb)
            y = torch.from_numpy(buf.n_ret[idx]) + torch.from_numpy(buf.n_disc[idx]) * boot
            if cfg.method == "ir-re3":
                y = y + ir_re3.intrinsic_reward(
                    model.encoder, nb, k=cfg.intrinsic_k, beta=cfg.intrinsic_beta
                )
    loss = F.mse_loss(pred, y.to(pred.dtype))
    tr.opt.zero_grad(set_to_none=True)
    loss.backward()
    if tr.cfg.rl.grad_clip > 0:
        torch.nn.utils.clip_grad_norm_(model.value_params(), tr.cfg.rl.grad_clip, foreach=True)
    tr.opt.step()
    predictor_step(tr, idx)
    return float(loss.detach())


def predictor_loss(model: Any, buf: Any, idx: np.ndarray) -> torch.Tensor | None:
    """Mean squared error of the predicted next pedestrian states (position in the frame of
    the record's robot, velocity) over the pedestrians visible in a record and in the one
    after it; None where no record of ``idx`` has a stored successor."""
    nxt = buf.nxt[idx]
    ok = (nxt >= 0) & buf.has_tr[idx]
    ok &= buf.gen[np.maximum(nxt, 0)] == buf.nxt_gen[idx]
    if not ok.any():
        return None
    keep = buf.slots(idx[ok], nxt[ok])  # the same slots in both: pedestrian by pedestrian
    src, dst = buf.batch(idx[ok], keep), buf.batch(nxt[ok], keep)
    shift = (dst["pos"] - src["pos"]).to(torch.float32)[:, None]
    target = torch.cat((dst["humans"][..., :2] + shift, dst["humans"][..., 2:4]), dim=-1)
    both = src["mask"] & dst["mask"]
    if not bool(both.any()):
        return None
    pred = model.predict_humans(src["robot"], src["humans"], src["mask"])[..., :4]
    return F.mse_loss(pred[both], target[both])


def predictor_step(tr: Any, idx: np.ndarray) -> None:
    """Fit the state predictor on the records ``idx`` (one Adam step)."""
    loss = predictor_loss(tr.model, tr.buffer, idx)
    if loss is None:
        return
    tr.pred_opt.zero_grad(set_to_none=True)
    loss.backward()
    tr.pred_opt.step()
