"""Settings fields declared once, with their option (:mod:`uamcts.study.options`)."""

from uamcts.study.options import *  # noqa: F403
from uamcts.study.options import __all__ as __all__
