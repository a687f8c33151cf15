"""IPOPT's iteration callback as a small base class: the sizes and names casadi asks of one,
written once, and :meth:`IterationCallback.iteration`, the one method a subclass writes."""

from __future__ import annotations

from typing import Any

import casadi


class IterationCallback(casadi.Callback):  # type: ignore[misc]
    """A ``casadi.Callback`` for ``nlpsol``'s ``iteration_callback`` option.

    casadi calls it after every IPOPT iteration with the iterate (unused here);
    :meth:`iteration` answers whether the solve should stop.

    Args:
        name: The casadi function's name.
        nx: Number of decision variables.
        ng: Number of constraint rows.
        np_: Number of parameters.
    """

    def __init__(self, name: str, nx: int, ng: int, np_: int) -> None:
        casadi.Callback.__init__(self)
        self._sizes = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "lam_p": np_, "f": 1}
        self.construct(name, {})

    def iteration(self) -> bool:
        """Called after each iteration; True stops the solve."""
        raise NotImplementedError

    def get_n_in(self) -> int:
        return int(casadi.nlpsol_n_out())

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return str(casadi.nlpsol_out(i))

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> casadi.Sparsity:
        size = self._sizes.get(str(casadi.nlpsol_out(i)), 0)
        return casadi.Sparsity.dense(size) if size else casadi.Sparsity(0, 0)

    def eval(self, arg: Any) -> list[int]:
        return [int(self.iteration())]
