"""``--implement NAME``: a World Athletics discus class on the design and aero flags (:mod:`discus_jax.implements`).

:func:`add_implement_flag` joins the design group (:func:`discus_jax.cli.flags.add_design_flags`);
:func:`apply_implement` puts the class's equipment into the design flags not given explicitly and
its table into an absent ``--aero-table`` (called by the design and aero mappings, once);
:func:`implement_box` is refine's box for the class.
"""

from __future__ import annotations

from .. import variables as V
from ..refinement.box import GA_BOX, Box
from ..variables import InputError

__all__ = ["add_implement_flag", "apply_implement", "implement_box"]


def add_implement_flag(g) -> None:
    """``--implement NAME`` (:mod:`discus_jax.implements`): the class whose equipment variables and
    coefficient table the design takes."""
    from ..implements import ALIASES, IMPLEMENTS

    g.add_argument(
        "--implement",
        default=None,
        choices=(*IMPLEMENTS, *ALIASES),
        metavar="NAME",
        help="World Athletics discus class: " + ", ".join(IMPLEMENTS) + " (aliases " + ", ".join(ALIASES) + "); "
        "sets I_T, m, D_FCA, R_MR, THK, w (flags given explicitly win) and, without --aero-table, the class's "
        "table (default: women, the seed's 1 kg discus); refine's box follows the class (I_T, m and the sizes)",
    )


def apply_implement(args) -> None:
    """Put ``--implement``'s equipment into the design flags not given explicitly and its table
    into an absent ``--aero-table`` (not with ``--no-aero``; idempotent; no-op without the flag)."""
    name = getattr(args, "implement", None)
    if name is None or getattr(args, "_implement_applied", False):
        return
    from ..implements import implement, implement_table_path
    from .flags import given_flags

    imp = implement(name)
    if getattr(args, "from_file", None) is not None:
        raise InputError(f"--implement {name} with --from {args.from_file}: the file gives the equipment; give one")
    given = given_flags(getattr(args, "argv", None))
    for var_name, value in imp.equipment().items():
        if V.VARIABLES[V.index(var_name)].flag not in given and hasattr(args, var_name):
            setattr(args, var_name, float(value))
    if (
        hasattr(args, "aero_table")
        and args.aero_table is None
        and not imp.is_default
        and not getattr(args, "no_aero", False)
    ):
        args.aero_table = implement_table_path(imp)
    args._implement_applied = True


def implement_box(args) -> Box:
    """The refinement box of ``--implement`` (Table 1's GA box without it)."""
    name = getattr(args, "implement", None)
    if name is None:
        return GA_BOX
    from ..implements import implement

    lo, hi = implement(name).ga_box()
    return Box(lo, hi)
