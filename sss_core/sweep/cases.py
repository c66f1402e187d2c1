"""A sweep's cases: the product of its axes, each a scene and its comparison with a stable id; and their placement.

Ids. A case's id is the suite's :func:`~sss_core.compare.suite.scene_key`
of its settings, methods, options and panel size: a hash of its parameters,
equal in every process and every run, so that a rerun finds the results of
the cases it has already done (``FOLDER/cases/<id>/``).

Placement (:func:`placement`). Two kinds of work are shared between cases
through the project's disk cache (:mod:`sss_core.cache`): the path-traced
reference image, which depends on the mesh, the material (for a
heterogeneous one, on its voxels too), the light, the camera and the
renderer's options but not on the solver's resolution, stencil, coefficient
mode or radiance model; and the tetrahedral mesh, which depends on the mesh
alone. The first case to need each shared piece builds it: it is submitted
first, with a higher priority (a reference's builder highest: it is the
expensive part), and the cases that need the same piece wait for it, then
read it from the cache instead of building it again at the same time. So
the first case of each mesh starts at once, the other materials and lights
of that mesh follow when its tetrahedral mesh exists, and the other
resolutions, stencils and radiance models of a scene when its reference
image does.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from sss_core.sweep.spec import SceneReader, SweepSpec, option_text

if TYPE_CHECKING:
    from sss_core.settings import SceneSettings

#: Priorities of submission: the builder of a path-traced reference, of a tetrahedral mesh, any other case.
PRIORITY_REFERENCE, PRIORITY_TETS, PRIORITY_OTHER = 20, 10, 0
#: Settings that change the solver's result but neither the path-traced image nor the tetrahedral mesh.
SOLVER_ONLY = ("resolution", "voxelize_method", "coefficient_mode", "shadow_map_resolution",
               "shadow_map_pixels_per_voxel", "neighbourhood", "radiance_model")


@dataclass(frozen=True, eq=False)
class SweepCase:
    """One case of a sweep.

    Parameters
    ----------
    case_id : str
        16 hex digits, a hash of the case's parameters.
    label : str
        The swept values, ``"model=sphere, resolution=8"``.
    parameters : dict
        Every scene option of ``sss render`` as it read them (vectors as ``X,Y,Z`` text): the table's columns.
    settings : SceneSettings
    methods : tuple of str
        Run in this order; the table's rows follow it (the reference last when it is not among them).
    reference : str
    options : dict
        Options per method (the dipole on a heterogeneous material's mean coefficients added).
    panel_size : (int, int)
    exposure : float
    """

    case_id: str
    label: str
    parameters: dict[str, Any]
    settings: SceneSettings
    methods: tuple[str, ...]
    reference: str
    options: dict[str, dict[str, Any]]
    panel_size: tuple[int, int]
    exposure: float = 0.0

    @property
    def table_methods(self) -> tuple[str, ...]:
        """The methods of the table's rows, in order: the compared ones, then the reference if it is not one."""
        return self.methods if self.reference in self.methods else (*self.methods, self.reference)

    def payload(self) -> dict[str, Any]:
        """The case as plain values, for a worker: unpickling them imports nothing (see :mod:`sss_core.sweep.task`)."""
        return {"case_id": self.case_id, "label": self.label, "parameters": dict(self.parameters),
                "settings": self.settings.to_dict(), "methods": list(self.methods), "reference": self.reference,
                "options": {k: dict(v) for k, v in self.options.items()}, "panel_size": list(self.panel_size),
                "exposure": self.exposure}

    @staticmethod
    def from_payload(values: Mapping[str, Any]) -> SweepCase:
        """The inverse of :meth:`payload`.

        Examples
        --------
        >>> from sss_core.commands.cli import add_scene_arguments, settings_from_args
        >>> from sss_core.sweep.cases import SweepCase, expand
        >>> from sss_core.sweep.spec import SceneReader, SweepSpec
        >>> case = expand(SweepSpec(axes={"light_dir": ((0, -1, 0),)}, reference="dipole"),
        ...               SceneReader(add_scene_arguments, settings_from_args))[0]
        >>> again = SweepCase.from_payload(case.payload())
        >>> again.settings == case.settings, again.payload() == case.payload()
        (True, True)
        """
        from sss_core.settings import SceneSettings

        return SweepCase(str(values["case_id"]), str(values["label"]), dict(values["parameters"]),
                         SceneSettings.from_dict(values["settings"]), tuple(values["methods"]),
                         str(values["reference"]), {k: dict(v) for k, v in values["options"].items()},
                         (int(values["panel_size"][0]), int(values["panel_size"][1])), float(values["exposure"]))

    def entry(self) -> dict[str, Any]:
        """What the table needs of a case that has no results yet (the sweep's JSON keeps it)."""
        return {"case_id": self.case_id, "label": self.label, "parameters": dict(self.parameters),
                "methods": list(self.table_methods), "reference": self.reference}


def plain_parameter(value: Any) -> Any:
    """A scene option's value for the table: a vector as ``X,Y,Z`` text, a number or text as it is.

    Examples
    --------
    >>> from sss_core.sweep.cases import plain_parameter
    >>> plain_parameter((0.0, -1.0, 0.25)), plain_parameter(12), plain_parameter(None)
    ('0,-1,0.25', 12, None)
    """
    if isinstance(value, (tuple, list)):
        return ",".join(f"{float(v):g}" for v in value)
    return value


def expand(spec: SweepSpec, reader: SceneReader) -> list[SweepCase]:
    """The cases of ``spec``: the product of its axes, in the spec's order (the last axis varies fastest).

    Examples
    --------
    >>> from sss_core.commands.cli import add_scene_arguments, settings_from_args
    >>> from sss_core.sweep.cases import expand
    >>> from sss_core.sweep.spec import SceneReader, SweepSpec
    >>> spec = SweepSpec(axes={"model": ("sphere", "torus"), "resolution": (8, 12)}, methods=("dijkstra",),
    ...                  reference="dipole")
    >>> cases = expand(spec, SceneReader(add_scene_arguments, settings_from_args))
    >>> [case.label for case in cases]
    ['model=sphere, resolution=8', 'model=sphere, resolution=12', 'model=torus, resolution=8', 'model=torus, resolution=12']
    >>> len({case.case_id for case in cases}), cases[0].table_methods
    (4, ('dijkstra', 'dipole'))
    """
    from sss_core.compare.engine import UNDER_TEST
    from sss_core.compare.suite import scene_key, scene_options
    from sss_core.plugins import method_for_radiance_model

    names = list(spec.axes)
    cases = []
    for combination in itertools.product(*(spec.axes[name] for name in names)):
        values = dict(zip(names, combination, strict=True))
        parameters, settings = reader.read({**spec.scene, **values})
        methods = list(spec.methods)
        # The method under test is the project's own, with the radiance model of the case (as sss compare adds it).
        under_test = method_for_radiance_model(settings.radiance_model)
        if not {UNDER_TEST, "dijkstra-spreading", "dijkstra-soft"} & set(methods) and under_test != spec.reference:
            methods.append(under_test)
        options = scene_options(settings, spec.options, [*methods, spec.reference])
        panel = (spec.width, spec.height)
        key = scene_key(settings, [*methods, spec.reference], options, panel)
        label = ", ".join(f"{name}={option_text(name, value)}" for name, value in values.items()) or settings.model
        cases.append(SweepCase(key, label, {k: plain_parameter(v) for k, v in parameters.items()}, settings,
                               tuple(methods), spec.reference, options, panel, spec.exposure))
    if len({case.case_id for case in cases}) != len(cases):
        from sss_core.errors import SSSInputError

        seen: dict[str, str] = {}
        for case in cases:
            if case.case_id in seen:
                raise SSSInputError(f"The sweep's cases '{seen[case.case_id]}' and '{case.label}' are the same scene "
                                    "(the values differ only in how they are written); give each value once.")
            seen[case.case_id] = case.label
    return cases


def shared_work(case: SweepCase) -> tuple[str, ...]:
    """The keys of the work ``case`` shares with others through the cache: its reference image, its tetrahedral mesh.

    Examples
    --------
    >>> from sss_core.commands.cli import add_scene_arguments, settings_from_args
    >>> from sss_core.sweep.cases import expand, shared_work
    >>> from sss_core.sweep.spec import SceneReader, SweepSpec
    >>> spec = SweepSpec(axes={"resolution": (8, 12)}, methods=("dijkstra", "tet-diffusion"), reference="path-traced")
    >>> low, high = expand(spec, SceneReader(add_scene_arguments, settings_from_args))
    >>> shared_work(low) == shared_work(high), len(shared_work(low))
    (True, 2)
    """
    from sss_core.medium.material import HETEROGENEOUS_KINDS

    settings = case.settings.to_dict()
    keys = []
    compared = set(case.table_methods)
    if "path-traced" in compared:
        # A heterogeneous medium is rendered from the voxels' coefficients: its image depends on the grid too.
        ignored = SOLVER_ONLY if case.settings.material.kind not in HETEROGENEOUS_KINDS else SOLVER_ONLY[2:]
        image = {k: v for k, v in settings.items() if k not in ignored}
        keys.append("path-traced " + json.dumps([image, case.options.get("path-traced", {})], sort_keys=True,
                                                default=str))
    if "tet-diffusion" in compared:
        mesh = {k: settings[k] for k in ("model", "size_mm", "mm_per_unit")}
        keys.append("tets " + json.dumps([mesh, case.options.get("tet-diffusion", {})], sort_keys=True, default=str))
    return tuple(keys)


@dataclass(frozen=True, eq=False)
class Placement:
    """How one case is submitted: its priority and the cases it waits for (the builders of what it shares)."""

    case: SweepCase
    priority: int
    after: tuple[str, ...]


def placement(cases: Sequence[SweepCase], finished: Mapping[str, object] | None = None) -> list[Placement]:
    """The order, priorities and waits of ``cases`` to run (see the module's docstring), builders first.

    ``finished`` holds the ids of cases done before: what they built is in
    the cache already, so nobody waits for a builder among the rest.

    A builder comes before every case that waits for it, in the spec's order
    and in the order returned (the first case of a mesh is the first of its
    tetrahedral mesh and of its reference image, so it has the highest
    priority and waits for nobody), so submitting in this order never
    refers to a case not submitted yet.

    Examples
    --------
    >>> from sss_core.commands.cli import add_scene_arguments, settings_from_args
    >>> from sss_core.sweep.cases import expand, placement
    >>> from sss_core.sweep.spec import SceneReader, SweepSpec
    >>> spec = SweepSpec(axes={"model": ("sphere", "torus"), "resolution": (8, 12)}, methods=("dijkstra",))
    >>> cases = expand(spec, SceneReader(add_scene_arguments, settings_from_args))
    >>> [(p.case.label, p.priority, len(p.after)) for p in placement(cases)]
    [('model=sphere, resolution=8', 20, 0), ('model=torus, resolution=8', 20, 0), ('model=sphere, resolution=12', 0, 1), ('model=torus, resolution=12', 0, 1)]
    """
    done = set(finished or ())
    builders: dict[str, str] = {}
    plans = []
    for case in cases:
        keys = shared_work(case)
        priority, after = PRIORITY_OTHER, []
        for key in keys:
            if key not in builders:
                builders[key] = case.case_id
                if case.case_id not in done:
                    priority = max(priority, PRIORITY_REFERENCE if key.startswith("path-traced") else PRIORITY_TETS)
            elif builders[key] not in done and builders[key] != case.case_id:
                after.append(builders[key])
        if case.case_id not in done:
            plans.append(Placement(case, priority, tuple(dict.fromkeys(after))))
    return sorted(plans, key=lambda plan: -plan.priority)  # a stable sort: the spec's order within a priority
