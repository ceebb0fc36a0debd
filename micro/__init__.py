"""Grain-scale statics: spring networks of disks solved directly.

The scripting interface (README, "The scripting interface")::

    import micro
    net = micro.triangular_lattice(columns, rows, K1=1.0, K2=1.0, disorder=0.0, cutoff=None, seed=None)
    sol = micro.solve(net, force=1.0, angle=90.0, floor="rigid", walls="roller",
                      one_sided=False, gravity=0.0)
    x, fz = sol.floor_forces()
    sol = micro.compress(net, strain=0.01)
    slab = micro.equivalent_slab(net, floor="rigid", walls="roller")
    x, fz = micro.series.floor_forces(columns, rows, K1=1.0, K2=1.0, floor="rigid", force=1.0, angle=90.0)
    pk = micro.deposit(columns, rows, polydispersity=0.0, friction=0.0, wall_friction=0.0,
                       kn=6000.0, kt=3000.0, seed=None)          # poured with LAMMPS
    pk = micro.compress_packing(columns, rows, pressure=6.0, seed=None)   # jammed, bidisperse
    path = micro.relax_load_path(pk, force, angle, increments)   # the same load path in LAMMPS
    micro.compare_states(path.states[-1], micro.solve(path.packing, force, angle, increments=increments))
    re = micro.rearrange(err)          # a refused load (PackingInstabilityError) relaxed on in LAMMPS
"""

from . import series
from .boundary import FloorModel
from .compress import compress
from .cosserat import cosserat_moduli
from .deposition import SIZE_DISTRIBUTIONS, NotAtRestError, compress_packing, deposit
from .engine import EngineUnavailableError
from .effective import EnsembleModuli, effective_moduli, effective_stiffness, ensemble_moduli
from .equivalent import body_force, equivalent_slab, total_weight, weight_per_particle
from .lattice import DISORDER_KINDS, ROW_SPACING, columns_for, dilute_bonds, dilution, slab_lattice, triangular_lattice
from .linsolve import AmgConvergenceError, SingularStiffnessError
from .network import Network
from .friction import PackingInstabilityError, PackingSolution, near_contacts, resting_state, solve, solve_packing
from .hexpack import hexagonal_packing
from .packing import Packing
from .response import LoadResponse, PackingResponse, RearrangedResponse, load_response
from .relax import EngineLoadPath, EngineState, RearrangedSolution, Rearrangement, RearrangementWarning, compare_states, rearrange, relax_load_path
from .statics import MAX_FORCE, DroppedLoadWarning, MechanismError, MicroSolution
from .tensionless import NoTensionlessEquilibriumError

__all__ = [
    "Network", "FloorModel", "MicroSolution", "triangular_lattice", "slab_lattice", "columns_for", "ROW_SPACING", "dilution", "dilute_bonds", "solve", "compress",
    "equivalent_slab", "body_force", "total_weight", "weight_per_particle", "SingularStiffnessError", "AmgConvergenceError", "DroppedLoadWarning", "DISORDER_KINDS",
    "NoTensionlessEquilibriumError", "Packing", "resting_state", "deposit", "compress_packing", "SIZE_DISTRIBUTIONS", "EngineUnavailableError",
    "NotAtRestError", "MechanismError", "MAX_FORCE",
    "PackingSolution", "PackingInstabilityError", "solve_packing", "near_contacts", "hexagonal_packing",
    "relax_load_path", "compare_states", "EngineState", "EngineLoadPath", "rearrange", "Rearrangement", "RearrangedSolution",
    "RearrangementWarning",
    "effective_moduli", "effective_stiffness", "cosserat_moduli", "ensemble_moduli", "EnsembleModuli",
    "load_response", "LoadResponse", "PackingResponse", "RearrangedResponse",
]
