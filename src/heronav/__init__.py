"""heronav: HERO-Sim and CrowdNav-HERO for crowd navigation research.

Subpackages follow the layers of the design (data flows upward):
``geometry`` -> ``layouts`` -> ``crowd`` -> ``sim`` -> ``envs`` -> ``predict`` -> ``policies`` ->
``train`` -> ``bench``. ``crowd`` and ``sim`` import neither gymnasium nor torch.
"""

__version__ = "0.1.0"
