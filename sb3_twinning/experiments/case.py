"""One paper scenario as one object: its methods, their roles, its figures, the paper's claims and their check.

The three scenarios of the paper (§5.2–5.4) are the :data:`~sb3_twinning.experiments.cases.CASES` registry;
``docs/experiments.md`` describes them. The roles (the baseline, the RT methods, a method's matched-twin
reference) are named here, so that the figures (:func:`~sb3_twinning.experiments.figures.case_figures`) and
the report (:mod:`~sb3_twinning.experiments.report`) never read meaning into method names.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, get_args

from sb3_twinning.experiments.records import Results

#: Figures a case can draw (:data:`~sb3_twinning.experiments.figures.CASE_FIGURES`), by paper figure:
#: ``rewards`` 6a/8a/11a, ``referee`` 8b–c/11b–c, ``twin_rewards`` 6b, ``assimilation`` 10a, ``q_value`` 10b,
#: ``buffer`` 9, ``flight`` 7, ``paths`` 11d.
FigureKind = Literal[
    "rewards", "referee", "twin_rewards", "assimilation", "q_value", "buffer", "flight", "paths"
]


@dataclass(frozen=True)
class MethodSpec:
    """How one method of a case is trained (two jobs with equal specs and seeds train identically).

    :param kind: ``"rt"`` (RTDDPG) or ``"ddpg"`` (the plain baseline).
    :param mode: RTDDPG ``mode`` (``"rt"`` or ``"model_based"``).
    :param twin_start: ``"as_given"`` (near-zero M3), ``"unbiased_offline"`` (the offline M3 twin file of the
        nominal drone) or ``"offline"`` (RTDDPG calibrates M3 offline on the method's own drone).
    :param assimilation_strategy: ``"max_variance"`` or ``"min_error"``.
    :param env_kwargs: ``FWMAV-v0`` overrides (the biases of case 3).
    """

    kind: str
    mode: str = "rt"
    twin_start: str = "as_given"
    assimilation_strategy: str = "max_variance"
    env_kwargs: dict[str, float] = field(default_factory=dict)


#: ``check(case, results, reference) -> Markdown bullet lines``; ``reference`` is the seed-mean final
#: reward of another case's :attr:`Case.reference_method` (None when that case was not run).
ClaimCheck = Callable[["Case", Results, float | None], list[str]]
#: ``notes(case, twin_file) -> Markdown bullet lines`` explaining the case's results.
NoteWriter = Callable[["Case", Path | None], list[str]]


@dataclass(frozen=True)
class Case:
    """One scenario of the paper.

    :param name: case name (also the results sub-folder and the report section).
    :param methods: method name → how it is trained, in the order its jobs are listed.
    :param paper: what the paper reports for this case, quoted in ``report.md``.
    :param claim_check: checks the paper's claims against results (:meth:`claims`).
    :param note_writer: findings that explain the results (:meth:`notes`).
    :param reward_figure: the paper's figure number of the reward curves (e.g. ``"6a"``).
    :param figures: the figures drawn, in order.
    :param baseline: the model-free DDPG baseline, if the case has one.
    :param model_based: the method whose live policy is always the model-based one, if any.
    :param rt_methods: the RT methods whose claims the paper makes.
    :param matched_twins: RT method → the same method with a twin calibrated offline on its own drone
        (the reference for what that drone can reach).
    :param reference_method: the method whose seed-mean final reward the other cases' claims compare with
        (case 1's RT from the unbiased offline twin), if any.
    """

    name: str
    methods: dict[str, MethodSpec]
    paper: str
    claim_check: ClaimCheck
    note_writer: NoteWriter
    reward_figure: str
    figures: tuple[FigureKind, ...]
    baseline: str | None = None
    model_based: str | None = None
    rt_methods: tuple[str, ...] = ()
    matched_twins: dict[str, str] = field(default_factory=dict)
    reference_method: str | None = None

    def __post_init__(self) -> None:
        roles = [self.baseline, self.model_based, self.reference_method, *self.rt_methods]
        roles += [*self.matched_twins, *self.matched_twins.values()]
        unknown = sorted({r for r in roles if r is not None} - set(self.methods))
        if unknown:
            raise ValueError(
                f"case {self.name!r}: roles name unknown methods {unknown}; methods: {list(self.methods)}"
            )
        bad = sorted(set(self.figures) - set(get_args(FigureKind)))
        if bad:
            raise ValueError(
                f"case {self.name!r}: unknown figures {bad}; known: {list(get_args(FigureKind))}"
            )

    def twinned(self, results: Results) -> Results:
        """The results of the methods that run a twin and a referee (RTDDPG, any mode), in results order.

        :param results: method → stacked records of this case.
        """
        return {m: r for m, r in results.items() if self.methods[m].kind == "rt"}

    def comparable_groups(self) -> dict[str, str]:
        """Method → the drone it flies (methods on the same drone are compared with each other)."""
        return {m: repr(sorted(spec.env_kwargs.items())) for m, spec in self.methods.items()}

    def claims(self, results: Results, reference: float | None = None) -> list[str]:
        """The paper's claims checked against ``results``.

        :param results: method → stacked records of this case.
        :param reference: seed-mean final reward of the :attr:`reference_method` of another case, if run.
        :return: Markdown bullet lines, each starting with HOLDS / DOES NOT HOLD.
        """
        return self.claim_check(self, results, reference)

    def notes(self, twin_file: Path | None = None) -> list[str]:
        """Findings that explain the results of this case.

        :param twin_file: the offline twin file, if the case was run with it.
        :return: Markdown bullet lines.
        """
        return self.note_writer(self, twin_file)
