"""``--prior PRIOR``: one posture-prior file for every method that reads one.

The methods of the learned prior (``qp_human``, ``wln_human``, ``lookup``; any recipe with a
``prior`` option) use the shipped prior unless told otherwise; :func:`with_prior` gives each of
them that does not name its own (``qp_human:prior=OTHER``) the file ``prior``, keeping its label
(so ``qp_human`` stays ``qp_human`` in the tables; the file's training participants are what the
report marks).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rhubm_qp.evaluate.specs import MethodSpec, parse_methods

#: The option of the methods that read a prior file.
PRIOR_OPTION = "prior"


def takes_prior(spec: MethodSpec) -> bool:
    """True if the spec's recipe has a ``prior`` option."""
    from rhubm_qp.ik.registry import recipe_options, resolve_recipe

    _, recipe = resolve_recipe(spec.method)
    named, _ = recipe_options(recipe)
    return PRIOR_OPTION in named


def with_prior(
    methods: str | Sequence[str | MethodSpec] | None, prior: str | Path | None
) -> list[MethodSpec]:
    """The method specs, those that read a prior and name none given ``prior`` (labels kept).

    Raises:
        PriorError: ``prior`` is not a readable posture-prior file (before any trial).
        MethodError: A bad method.
    """
    specs = parse_methods(methods)
    if prior is None:
        return specs
    from rhubm_qp.prior.shipped import cached_prior

    path = str(Path(prior).expanduser().absolute())  # dask workers run elsewhere
    cached_prior(path)  # a bad file fails here, once, with its name
    out = []
    for spec in specs:
        if takes_prior(spec) and PRIOR_OPTION not in dict(spec.options):
            spec = MethodSpec(spec.label, spec.method, (*spec.options, (PRIOR_OPTION, path)))
        out.append(spec)
    return out


__all__ = ["PRIOR_OPTION", "takes_prior", "with_prior"]
