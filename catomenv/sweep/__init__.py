"""Parameter sweeps over scene configs, on this machine or on Ray.

The paper's figures are sweeps (mu, E, size; Figs. 10-12, 19), and so are most studies
built on them. One sweep = a validated base config, a grid of dotted keys, an engine:

* :mod:`.grid` -- ``--grid KEY=V1,V2`` parsing, the Cartesian product, the config hash
  that names a run;
* :mod:`.worker` -- what a worker does with one config (``measure_curve``; the columns are
  passed through, whatever they are), compiling ahead, identity and thread limits;
* :mod:`.engines` -- the engine interface, the local engine (in process or a forked pool)
  and the current-engine context the figure sweeps use;
* :mod:`.ray_engine` -- warm Ray actors (the only module that imports Ray; extra ``ray``);
* :mod:`.driver` -- manifest, per-run results, ``--resume``, the tidy ``sweep.csv``.

``catomenv sweep CONFIG --grid module.mu=0.1,0.3 --out DIR [--engine ray --address A]``
is the command line (:mod:`catomenv.commands.sweep`); ``catomenv reproduce --engine ray``
runs the figure sweeps through the same engines.
"""

from .driver import assemble, run_sweep
from .engines import ENGINES, Engine, LocalEngine, current_engine, make_engine, use_engine
from .grid import Run, config_hash, expand, parse_grid
from .worker import run_point

__all__ = [
    "ENGINES",
    "Engine",
    "LocalEngine",
    "Run",
    "assemble",
    "config_hash",
    "current_engine",
    "expand",
    "make_engine",
    "parse_grid",
    "run_point",
    "run_sweep",
    "use_engine",
]
