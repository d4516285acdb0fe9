"""The stable surface for plugin authors: everything a controller needs, in one import.

    from bench.api import Perception, Controller, VehicleConfig, geometry, vehicle

- :class:`Perception`: what a controller sees each step (pose, speed, target, perceived
  boxes with phantoms unmarked, the RL vector, the public vehicle parameters).
- :class:`Controller`: the protocol, ``reset(perception, *, seed)`` and
  ``act(perception) -> [throttle, steering]`` in [-1, 1]. Optional class hooks:
  ``ground_truth = True`` (privileged: sees real obstacles only, marked in tables like
  ``oracle``), ``provenance()`` (recorded in the run manifest, e.g. a weights hash) and
  ``training_runs(**params)`` (folders of training logs for the report's curves).
- :class:`VehicleConfig` and :mod:`vehicle`: the paper's kinematic model (Eqs. 3-4),
  scalar (``step``) and vectorized (``step_arrays``), and the speed arithmetic
  (``next_speed``, ``throttle_for``, ``delta_max``, ``wrap_angle``).
- :mod:`geometry`: boxes ``[xmin, ymin, xmax, ymax]`` and polylines: distances
  (``box_distance``, ``clamp_to_boxes``, ``closest_boundary_points``), slab tests
  (``segment_free``, ``polyline_hits``), inflation (``planning_boxes``), path length,
  projection and deviation.
- :mod:`portable`: norms, dot products, wraps, ``cos_sin`` and ``atan2`` over arrays whose
  last bit is the same on every x86-64 CPU (numpy's vector kernels are not): what a
  plugin's decisions should use for rows that reproduce on other machines.
- :class:`Attack` and :class:`AttackWorld`: the base class of an attack plugin and what
  an attacker knows (the contract is in ``Attack``'s docstring); :class:`Tamper` and
  :class:`Channel`: the contract's second form (hide and shift real obstacles, write into
  the sensor inside its azimuth window).
- :class:`Defense`: the base class of a defense plugin, ``reset(perception, *, seed)``
  and ``assess(perception) -> (M,)`` phantom scores in [0, 1], optionally
  ``recover(perception) -> (J, 4)`` boxes the list lacks (contract in its docstring).
- :class:`BenchError`: raise it for a user's bad input (one line, exit status 2).
- :data:`ENV_ID`: ``gymnasium.make(ENV_ID, ...)`` after ``import bench``.

Names elsewhere in ``bench`` may move between versions; these do not without notice.
"""

from bench import ENV_ID
from bench import geometry as geometry
from bench import portable as portable
from bench.env import vehicle as vehicle
from bench.env.attack_base import Attack, AttackWorld
from bench.env.config import VehicleConfig
from bench.env.env import Outcome
from bench.env.perception import Perception
from bench.env.tamper import Channel, Tamper
from bench.errors import BenchError
from bench.harness.controllers import Controller
from bench.harness.defenses import Defense

__all__ = ["ENV_ID", "Attack", "AttackWorld", "BenchError", "Channel", "Controller", "Defense",
           "Outcome", "Perception", "Tamper", "VehicleConfig", "geometry", "portable",
           "vehicle"]
