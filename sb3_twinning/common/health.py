"""No silent degradation: when RT's model-based branch stops working, RT says so (once) and logs it.

The model-based update pauses while the referee's RVET fail is active, after a failed twin fit, and while
the assimilation buffer is empty (no finite real episode yet). A pause of a few episodes is the mechanism
working; a pause that lasts means RT is running as its model-free algorithm alone.
:class:`ModelBasedHealth` counts consecutive paused episodes and gives one warning, naming the reason, when
they reach :data:`DEGRADED_AFTER`.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Consecutive paused episodes after which RT warns that the model-based branch is not running.
DEGRADED_AFTER = 10


@dataclass
class ModelBasedHealth:
    """Consecutive episodes in which the model-based update was paused, and whether RT has said so.

    :param paused_streak: consecutive paused episodes.
    :param warned: the warning was given (once per model).
    """

    paused_streak: int = 0
    warned: bool = False

    def update(self, reason: str | None) -> str | None:
        """Record one episode; the warning to give now, if any.

        :param reason: why the update was paused this episode, or None if it ran.
        """
        self.paused_streak = 0 if reason is None else self.paused_streak + 1
        if reason is None or self.warned or self.paused_streak < DEGRADED_AFTER:
            return None
        self.warned = True
        return (
            f"RT's model-based branch has been paused for {self.paused_streak} consecutive episodes ({reason}): "
            "RT is running as its model-free algorithm alone. Logged as rt/mb_paused_streak."
        )

    @property
    def degraded(self) -> bool:
        """The update has been paused for at least :data:`DEGRADED_AFTER` episodes in a row."""
        return self.paused_streak >= DEGRADED_AFTER
