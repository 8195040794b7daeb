"""
Planner configuration: the paper's Table I as defaults, validated on construction.

:class:`PlannerConfig` is the single schema of the core's parameters. Every field carries
its description, unit and allowed range as dataclass metadata; :data:`CORE_PARAMETERS`
exposes the same information as :class:`ParameterSpec` rows, which the ROS node uses to
declare its parameters (``ros2 param describe``), to write ``config/planner.yaml`` and to
build the README's parameter table. Field names are the ROS parameter names.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
import math
from typing import Any, Literal, Optional, Tuple

ShorteningMode = Literal['paper', 'farthest', 'optimal', 'taut']
"""A path shortening mode (see :mod:`~apf_dwa_planner.core.shortening`)."""

SHORTENING_MODES: Tuple[ShorteningMode, ...] = ('paper', 'farthest', 'optimal', 'taut')

EscapeMode = Literal['auto', 'paper', 'boundary', 'navigation']
"""How the improved method escapes a local minimum (:mod:`~apf_dwa_planner.core.planner`)."""

ESCAPE_MODES: Tuple[EscapeMode, ...] = ('auto', 'paper', 'boundary', 'navigation')

ParameterKind = Literal['double', 'integer', 'string', 'bool', 'double_array']
"""The type of a parameter, as ROS 2 names it."""


@dataclass(frozen=True)
class ParameterSpec:
    """
    One row of the parameter schema.

    Attributes
    ----------
    name : str
        Parameter name (also the :class:`PlannerConfig` field name).
    kind : str
        One of ``'double'``, ``'integer'``, ``'string'``, ``'bool'``, ``'double_array'``.
    default : Any
        Default value (a tuple for arrays).
    description : str
        One-line description shown by ``ros2 param describe``.
    unit : str
        Unit of the value, empty when dimensionless.
    minimum, maximum : float or None
        Inclusive numeric range, ``None`` when unbounded on that side.
    choices : tuple of str
        Allowed values of a string parameter, empty when free.
    read_only : bool
        Whether the value may only be set at start-up.

    """

    name: str
    kind: ParameterKind
    default: Any
    description: str
    unit: str = ''
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    choices: Tuple[str, ...] = ()
    read_only: bool = False

    def check(self, value: Any) -> Optional[str]:
        """
        Return why ``value`` is not allowed for this parameter, or ``None`` if it is.

        Parameters
        ----------
        value : Any
            Candidate value, already converted to the parameter's Python type.

        Returns
        -------
        str or None
            A message naming the parameter and the value, or ``None`` when valid.

        """
        if self.kind == 'bool':
            if not isinstance(value, bool):
                return f'{self.name} must be a bool, got {value!r}'
            return None
        if self.kind == 'string':
            if not isinstance(value, str):
                return f'{self.name} must be a string, got {value!r}'
            if self.choices and value not in self.choices:
                return f'{self.name} must be one of {", ".join(self.choices)}, got {value!r}'
            return None
        if self.kind == 'double_array':
            try:
                items = [float(v) for v in value]
            except (TypeError, ValueError):
                return f'{self.name} must be a list of numbers, got {value!r}'
            bad = [v for v in items if not math.isfinite(v)]
            if bad:
                return f'{self.name} must contain finite numbers, got {bad[0]!r}'
            return None
        if self.kind == 'integer':
            if isinstance(value, bool) or not isinstance(value, int):
                return f'{self.name} must be an integer, got {value!r}'
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            return f'{self.name} must be a number, got {value!r}'
        if not math.isfinite(value):
            return f'{self.name} must be finite, got {value!r}'
        unit = f' {self.unit}' if self.unit else ''
        if self.minimum is not None and value < self.minimum:
            return f'{self.name} must be >= {self.minimum:g}{unit}, got {value!r}'
        if self.maximum is not None and value > self.maximum:
            return f'{self.name} must be <= {self.maximum:g}{unit}, got {value!r}'
        return None


def _param(default: Any, kind: ParameterKind, description: str, unit: str = '',
           minimum: Optional[float] = None, maximum: Optional[float] = None,
           choices: Tuple[str, ...] = ()) -> Any:
    """Declare a :class:`PlannerConfig` field together with its schema row."""
    meta = {'kind': kind, 'description': description, 'unit': unit,
            'minimum': minimum, 'maximum': maximum, 'choices': choices}
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class PlannerConfig:
    """
    Parameters of the improved APF planner (Hu et al. 2019, Table I defaults).

    Construction validates every field and the cross-field rules and raises
    :class:`ValueError` with a message naming the field and the value. Use
    :func:`dataclasses.replace` to derive a changed copy (it validates too).
    """

    k_att: float = _param(
        5.0, 'double', 'Attractive gain k_att of eqs. (1)-(2)', '1/s^2', 1e-9, 1e6)
    k_rep: float = _param(
        15.0, 'double', 'Repulsive gain k_rep of the classic repulsive field', 'm^3/s^2',
        0.0, 1e6)
    step_size: float = _param(
        0.1, 'double', 'Length of one planning step (Stepsize); radius of the escape circle',
        'm', 1e-4, 10.0)
    rho_0: float = _param(
        2.0, 'double', 'Influence distance rho_0 of one obstacle, measured from its surface',
        'm', 1e-3, 1e3)
    d_0: float = _param(
        2.0, 'double', 'Distance d_0 beyond which the attractive force is constant, eq. (2)',
        'm', 1e-3, 1e3)
    dist_max: float = _param(
        2.0, 'double', 'Clamp dist(x,y)_max of the escape score dist term, eq. (3)', 'm',
        1e-3, 1e3)
    safety_margin: float = _param(
        0.2, 'double', 'Half-width of the rectangle around a segment (Section IV); the '
        'clearance every path point and segment keeps from obstacle surfaces', 'm', 0.0, 10.0)
    num_candidates: int = _param(
        360, 'integer', 'Number of escape candidates on the circle of radius step_size',
        '', 8, 100000)
    goal_tolerance: float = _param(
        0.1, 'double', 'The robot steps straight onto the goal from within this distance; '
        'must be >= step_size', 'm', 1e-4, 100.0)
    max_iterations: int = _param(
        10000, 'integer', 'Largest number of planning steps computed (APF steps, look-aheads '
        'and escape steps) before NO_VALID_PATH', '', 1, 10000000)
    timeout: float = _param(
        1.0, 'double', 'Wall-clock budget of one plan before TIMEOUT', 's', 1e-4, 3600.0)
    world_bounds: Tuple[float, ...] = _param(
        (), 'double_array', 'World rectangle [xmin, ymin, xmax, ymax]; empty for none', 'm')
    shortening: str = _param(
        'taut', 'string', 'Path shortening: taut (the default: the farthest pass pulled tight '
        'round the obstacles inflated by safety_margin, vertices off the raw points), paper '
        '(the greedy pass of Section IV), farthest (jump to the farthest clear point), optimal '
        '(shortest subsequence of the raw points)', '',
        choices=SHORTENING_MODES)
    escape: str = _param(
        'auto', 'string', 'Escape from local minima: auto (boundary among circles, navigation '
        "on a map), paper (the paper's Section III.B: move to the best point of the score G "
        "until the potential is below the minimum's; may fail in deep traps), boundary (round "
        'the obstacles, Bug2 family; G picks the side), navigation (down the navigation '
        'function of a grid, APF again where it makes headway)', '',
        choices=ESCAPE_MODES)
    oscillation_window: int = _param(
        20, 'integer', 'A local minimum is declared when a step returns within '
        'step_size/2 of one of this many previous points', '', 2, 100000)

    def __post_init__(self) -> None:
        """Validate single values, then the cross-field rules."""
        # Accept any sequence for world_bounds but store an immutable tuple.
        bounds = self.world_bounds
        try:
            object.__setattr__(self, 'world_bounds', tuple(float(v) for v in bounds))
        except (TypeError, ValueError):
            raise ValueError(f'world_bounds must be a list of numbers, got {bounds!r}')
        for spec in CORE_PARAMETERS:
            value = getattr(self, spec.name)
            if spec.kind == 'double' and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
                object.__setattr__(self, spec.name, value)
            problem = spec.check(value)
            if problem is not None:
                raise ValueError(problem)
        problem = cross_field_problem(self)
        if problem is not None:
            raise ValueError(problem)

    @property
    def bounds(self) -> Optional[Tuple[float, float, float, float]]:
        """World rectangle as ``(xmin, ymin, xmax, ymax)`` in m, or ``None``."""
        if not self.world_bounds:
            return None
        xmin, ymin, xmax, ymax = self.world_bounds
        return (xmin, ymin, xmax, ymax)


def cross_field_problem(config: PlannerConfig) -> Optional[str]:
    """
    Return why a combination of fields is not allowed, or ``None``.

    Parameters
    ----------
    config : PlannerConfig
        Configuration whose single values are already valid.

    Returns
    -------
    str or None
        A message naming the fields and values involved.

    """
    if config.goal_tolerance < config.step_size:
        return (f'goal_tolerance ({config.goal_tolerance:g} m) must be >= step_size '
                f'({config.step_size:g} m), or the robot could circle the goal')
    bounds = config.world_bounds
    if bounds:
        if len(bounds) != 4:
            return (f'world_bounds must be empty or [xmin, ymin, xmax, ymax], '
                    f'got {len(bounds)} values')
        xmin, ymin, xmax, ymax = bounds
        if not (xmin < xmax and ymin < ymax):
            return f'world_bounds needs xmin < xmax and ymin < ymax, got {list(bounds)}'
    return None


def _spec_from_field(f: Any) -> ParameterSpec:
    meta = f.metadata
    return ParameterSpec(name=f.name, kind=meta['kind'], default=f.default,
                         description=meta['description'], unit=meta['unit'],
                         minimum=meta['minimum'], maximum=meta['maximum'],
                         choices=meta['choices'])


CORE_PARAMETERS: Tuple[ParameterSpec, ...] = tuple(
    _spec_from_field(f) for f in fields(PlannerConfig))
"""Schema rows of every :class:`PlannerConfig` field, in declaration order."""
