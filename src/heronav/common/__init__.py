"""heronav.common: the layer every other subpackage may import; it imports none of them.

- :mod:`heronav.common.config`: :class:`ConfigBase` (typed, validated, YAML round-trip frozen
  dataclass configs), :class:`ConfigError` and the field helper :func:`bounded`;
- :mod:`heronav.common.errors`: :class:`UserInputError` (a ``ValueError`` naming the bad input)
  and how the command line reports expected errors (one ``error: <what>: <why>`` line, status 2);
- :mod:`heronav.common.files`: atomic file writes (:func:`atomic_file`, :func:`write_atomic`);
- :mod:`heronav.common.checkpoints`: torch payloads written atomically and read with
  ``weights_only=True`` (:func:`save_torch`, :func:`load_torch`); imports torch, so it is not
  imported here.
"""

from heronav.common.config import ConfigBase, ConfigError, bounded
from heronav.common.errors import FileFormatError, UserInputError
from heronav.common.files import atomic_file, write_atomic

__all__ = [
    "ConfigBase",
    "ConfigError",
    "FileFormatError",
    "UserInputError",
    "atomic_file",
    "bounded",
    "write_atomic",
]
