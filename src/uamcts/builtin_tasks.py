"""The built-in tasks of ``uamcts reproduce``, registered in this order, one line each
(a plugin registers its own: ``docs/architecture.md``)."""

from uamcts.mixing.settings import MIXING_TASK
from uamcts.pouring.settings import POURING_TASK
from uamcts.study.tasks import register_task

register_task(POURING_TASK)
register_task(MIXING_TASK)
