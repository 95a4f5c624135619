"""S-type at the public levels: the public one-factory presets' own order-up-to rule.

The public supply-chain simulator that the one-factory presets come from ships its stores
up to one shared level and orders its factory up to another, at levels its scripts call
optimal (:data:`tasks.scim.instance.PUBLIC_ORDER_UP_TO`). This method runs that rule
(:class:`tasks.scim.stype.PublicOrderUpTo`) at those levels, with nothing to train, beside
``s-type``, which grid-searches its own levels on training episodes.
"""

from __future__ import annotations

from bench import Method, Param, method
from tasks.protocols import OrderUpToTask
from tasks.scim import SCIM
from tasks.scim.instance import PUBLIC_ORDER_UP_TO
from tasks.scim.stype import CHECKS, PublicOrderUpTo


@method
class STypePublic(Method):
    """The public rule at the public levels (store, factory) of the task's instance."""

    name = "s-type-public"
    requires = (OrderUpToTask,)
    parameters = {
        "check": Param("public", "the rule's availability test: public (the public rule's "
                                 "own, on the production ordered two steps ago) or exact "
                                 "(the factory's stock now)", choices=CHECKS),
    }

    @classmethod
    def skip(cls, task) -> tuple[bool, str]:
        if not issubclass(task, SCIM):
            return True, "the public S-type rule belongs to the public one-factory SCIM presets"
        return False, ""

    def policy(self, task, ctx):
        instance = task.params["instance"]
        if instance not in PUBLIC_ORDER_UP_TO:
            raise ValueError(f"instance: {instance!r} has no public levels; s-type-public runs "
                             f"on {', '.join(PUBLIC_ORDER_UP_TO)}")
        store, factory = PUBLIC_ORDER_UP_TO[instance]
        return PublicOrderUpTo(task, store, factory, check=ctx["check"])
