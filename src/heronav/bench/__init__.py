"""The benchmark commands (``heronav eval``, ``render``, ``demo``) and the clairvoyant
reference; the evaluation runner and metrics they use are :mod:`heronav.evaluation`."""
