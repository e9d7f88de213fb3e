"""GINKO's memory (paper, section 2): each action's characteristic regions, behaviours and data.

``region_memory`` (``RegionMemory``: classifying, learning and repartitioning), ``state`` (an
action's data, region tree and regions), ``inputs`` (what a memory is given, checked) and
``persistence`` (its files: ``to_dict``/``from_dict``, ``save``/``load``).
"""
from ginko_learner.memory.persistence import FORMAT, FORMAT_VERSION
from ginko_learner.memory.region_memory import Observation, RegionMemory
from ginko_learner.parameters import CONSISTENCIES, REPARTITIONINGS

__all__ = ['CONSISTENCIES', 'FORMAT', 'FORMAT_VERSION', 'Observation', 'REPARTITIONINGS',
           'RegionMemory']
