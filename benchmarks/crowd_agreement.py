"""Agreement of heronav's ORCA with RVO2 (pyrvo) on seeded one-step cases, per case kind.

Prints, for each kind (open space, rectangles, L/U shapes, a room with walls): the agents
compared, how many are well-conditioned (see ``heronav.crowd.validation``), the largest error
on those, and the share of all agents within the tolerance.

Usage: ``python benchmarks/crowd_agreement.py [--cases 300] [--tol 1e-5]``
"""

from __future__ import annotations

import argparse

from heronav.crowd import OrcaParams
from heronav.crowd.validation import KINDS, agreement


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=300, help="seeded cases per kind")
    ap.add_argument("--tol", type=float, default=1e-5)
    args = ap.parse_args()
    params = OrcaParams()
    print(
        f"{'kind':>11} {'cases':>6} {'agents':>7} {'well-cond.':>11} {'max err (well)':>15} "
        f"{'mismatched':>11} {'all within tol':>15}"
    )
    for kind in KINDS:
        r = agreement(kind, range(args.cases), params, tol=args.tol)
        print(
            f"{kind:>11} {r.cases:>6} {r.agents:>7} {r.well_conditioned:>11} "
            f"{r.max_error_well:>15.2e} {len(r.mismatched):>11} "
            f"{r.within_tol_all / r.agents:>14.1%}"
        )


if __name__ == "__main__":
    main()
