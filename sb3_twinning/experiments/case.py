"""One paper scenario as one object: its study, the methods' roles, its figures, the paper's claims and their check.

A case is a :class:`~sb3_twinning.experiments.study.Study` (its methods on FWMAV-v0, the per-episode protocol)
with what the paper says about it. The three scenarios of the paper (§5.2–5.4) are the
:data:`~sb3_twinning.experiments.paper.CASES` registry; ``docs/experiments.md`` describes them. The roles (the
baseline, the RT methods, a method's matched-twin reference, the baselines the paper does not have, side
studies such as an ablation) are named here, so that the figures
(:func:`~sb3_twinning.experiments.figures.case_figures`) and the report (:mod:`~sb3_twinning.experiments.report`)
never read meaning into method names.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal, get_args

from sb3_twinning.experiments.records import Results
from sb3_twinning.experiments.study import Method, Study

#: Figures a case can draw (:data:`~sb3_twinning.experiments.figures.CASE_FIGURES`), by paper figure:
#: ``rewards`` 6a/8a/11a, ``referee`` 8b–c/11b–c, ``twin_rewards`` 6b, ``assimilation`` 10a, ``q_value`` 10b,
#: ``buffer`` 9, ``flight`` 7, ``paths`` 11d.
FigureKind = Literal[
    "rewards", "referee", "twin_rewards", "assimilation", "q_value", "buffer", "flight", "paths"
]
#: ``check(case, results, reference) -> Markdown bullet lines``; ``reference`` is the seed-mean final
#: reward of another case's :attr:`Case.reference_method` (None when that case was not run).
ClaimCheck = Callable[["Case", Results, float | None], list[str]]
#: ``check(case, study, results) -> Markdown bullet lines`` of a side study (:class:`SideStudy`): ``results``
#: are all of the case's, the studies' included.
StudyCheck = Callable[["Case", "SideStudy", Results], list[str]]
#: ``notes(case) -> Markdown bullet lines`` explaining the case's results.
NoteWriter = Callable[["Case"], list[str]]


@dataclass(frozen=True)
class SideStudy:
    """Extra methods of a case that answer one question about its results (an ablation, or the same methods
    with other settings); ``reproduce`` runs them unless ``--no-side-studies`` and reports them in a
    section of their own, next to the case's :attr:`compared` methods (never in the case's own table,
    figures and claims).

    :param title: the report's section title (``### <title>``) and the printed summary's.
    :param folder: the figures' sub-folder.
    :param methods: the study's methods (each also in :attr:`Case.methods`).
    :param compared: the case's own methods shown next to them.
    :param question: what they test, quoted in the report.
    :param check: checks the answer (:data:`StudyCheck`).
    :param figures: the figures drawn for them and the compared methods, in order.
    """

    title: str
    folder: str
    methods: tuple[str, ...]
    compared: tuple[str, ...]
    question: str
    check: StudyCheck
    figures: tuple[FigureKind, ...] = ("rewards",)


@dataclass(frozen=True)
class Case:
    """One scenario of the paper.

    :param study: the methods and how they are trained and recorded; its name is the case's (the results
        sub-folder and the report section).
    :param paper: what the paper reports for this case, quoted in ``report.md``.
    :param claim_check: checks the paper's claims against results (:meth:`claims`).
    :param note_writer: findings that explain the results (:meth:`notes`).
    :param reward_figure: the paper's figure number of the reward curves (e.g. ``"6a"``).
    :param figures: the figures drawn, in order.
    :param baseline: the model-free DDPG baseline of the paper, if the case has one.
    :param extra_baselines: model-free baselines the paper does not have (SB3's TD3 and SAC): in the case's
        table and figures, not in the paper's claims, and their final reward does not move the "episode to
        90 %" goal (:func:`~sb3_twinning.experiments.report.summary_rows`).
    :param model_based: the method whose live policy is always the model-based one, if any.
    :param rt_methods: the RT methods whose claims the paper makes.
    :param matched_twins: RT method → the same method with a twin calibrated offline on its own drone
        (the reference for what that drone can reach).
    :param reference_method: the method whose seed-mean final reward the other cases' claims compare with
        (case 1's RT from the unbiased offline twin), if any.
    :param studies: the case's side studies (:class:`SideStudy`), in report order.
    """

    study: Study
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
    extra_baselines: tuple[str, ...] = ()
    studies: tuple[SideStudy, ...] = ()

    @property
    def name(self) -> str:
        """The case's (and its study's) name."""
        return self.study.name

    @property
    def methods(self) -> Mapping[str, Method]:
        """Method name → method, in job order (the study's)."""
        return self.study.methods

    def __post_init__(self) -> None:
        roles = [self.baseline, self.model_based, self.reference_method, *self.rt_methods]
        roles += [*self.matched_twins, *self.matched_twins.values(), *self.extra_baselines]
        roles += [*self.side_methods, *(m for study in self.studies for m in study.compared)]
        unknown = sorted({r for r in roles if r is not None} - set(self.methods))
        if unknown:
            raise ValueError(
                f"case {self.name!r}: roles name unknown methods {unknown}; methods: {list(self.methods)}"
            )
        figures = [*self.figures, *(kind for study in self.studies for kind in study.figures)]
        bad = sorted(set(figures) - set(get_args(FigureKind)))
        if bad:
            raise ValueError(
                f"case {self.name!r}: unknown figures {bad}; known: {list(get_args(FigureKind))}"
            )

    @property
    def side_methods(self) -> tuple[str, ...]:
        """The methods of the case's side :attr:`studies` (none without one)."""
        return tuple(m for study in self.studies for m in study.methods)

    def run_methods(self, side_studies: bool = False) -> list[str]:
        """The methods ``reproduce`` trains, in order: all, or all but the side studies' ones.

        :param side_studies: include the :attr:`side_methods`.
        """
        return [m for m in self.methods if side_studies or m not in self.side_methods]

    def paper_methods(self) -> list[str]:
        """The methods of the paper's comparison: neither :attr:`extra_baselines` nor :attr:`side_methods`."""
        return [m for m in self.methods if m not in (*self.extra_baselines, *self.side_methods)]

    def main_results(self, results: Results) -> Results:
        """The results of the case's own table, figures and claims: all but the side studies' methods.

        :param results: method → stacked records of this case.
        """
        return {m: r for m, r in results.items() if m not in self.side_methods}

    def study_results(self, study: SideStudy, results: Results) -> Results:
        """The results of a side study's section: its compared methods and its own, in results order (empty
        when none of its own methods was run).

        :param study: one of :attr:`studies`.
        :param results: method → stacked records of this case.
        """
        if not any(m in study.methods for m in results):
            return {}
        shown = {*study.compared, *study.methods}
        return {m: r for m, r in results.items() if m in shown}

    def twinned(self, results: Results) -> Results:
        """The results of the methods that run a twin and a referee (RTDDPG, any mode), in results order.

        :param results: method → stacked records of this case.
        """
        return {m: r for m, r in results.items() if self.methods[m].entry.is_rt}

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

    def notes(self) -> list[str]:
        """Findings that explain the results of this case.

        :return: Markdown bullet lines.
        """
        return self.note_writer(self)
