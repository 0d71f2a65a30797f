"""A constraint function g(x) computed in numpy, with its exact derivatives, as a CasADi Function.

IPOPT (through casadi.Opti) needs g, its Jacobian and the Hessian of the Lagrangian. CasADi
differentiates a Function by the derivative Functions it offers, so the one built here offers

    g(x) -> u                                        the value
    jac_g(x, u) -> ∂u/∂x                             sparse, for IPOPT's constraint Jacobian
    adj1_g(x, u, λ) -> (∂u/∂x)ᵀ·λ                    the reverse mode, for the gradient
    jac_adj1_g(x, u, λ, ·) -> (∇²(λ·u), 0, (∂u/∂x)ᵀ) whose first block is the Hessian

so that the Hessian of the Lagrangian CasADi builds is the `problem`'s own (checked against
finite differences in test/test_optimize.py). CasADi's own AD of the same expressions works too,
but costs about ten times more per iteration at 8,000 control samples (docs in
fjr_dlcc.optimize).

`problem` gives x_size, constraint_count, value(x), sparsity() (rows and columns of the
Jacobian's nonzeros in CSC order), jacobian(x) (those nonzeros), hessian_sparsity() (what the
Hessian can hold, likewise) and hessian(x, λ) (dense).
"""

import casadi as ca
import numpy as np


def _sparsity(rows, cols, shape):
    """The CasADi Sparsity of nonzeros (rows, cols) listed in CSC order."""
    colind = np.searchsorted(cols, np.arange(shape[1] + 1))
    return ca.Sparsity(shape[0], shape[1], colind.tolist(), np.asarray(rows).tolist())


class _Callback(ca.Callback):
    """A Callback of fixed sparsities that computes its outputs on CasADi's buffers (no copies).

    `compute(inputs)` gets the inputs' nonzeros as numpy arrays and returns the outputs'
    nonzeros (CSC order); converting numpy arrays to DM would cost milliseconds per call.
    """

    def __init__(self, name, inputs, outputs, compute, opts):
        ca.Callback.__init__(self)
        self._inputs, self._outputs, self._compute = inputs, outputs, compute
        self.construct(name, {**opts, 'enable_fd': False})

    def get_n_in(self):
        return len(self._inputs)

    def get_n_out(self):
        return len(self._outputs)

    def get_sparsity_in(self, i):
        return self._inputs[i]

    def get_sparsity_out(self, i):
        return self._outputs[i]

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        values = self._compute([np.frombuffer(a, dtype=float) for a in arg])
        for buffer, value in zip(res, values):
            if buffer is not None and len(buffer):
                np.frombuffer(buffer, dtype=float)[:] = value
        return 0


class ExactConstraints:
    """The CasADi Function `function` of `problem`'s constraints, with exact derivatives."""

    def __init__(self, name, problem):
        self.problem = problem
        nx, ng = problem.x_size, problem.constraint_count
        rows, cols = problem.sparsity()
        self.jacobian_sparsity = _sparsity(rows, cols, (ng, nx))
        self._transposed = np.lexsort((cols, rows))  # CSC of the transpose: by row, then column
        transposed = _sparsity(cols[self._transposed], rows[self._transposed], (nx, ng))
        h_rows, h_cols = problem.hessian_sparsity()
        hessian_sparsity = _sparsity(h_rows, h_cols, (nx, nx))
        h_flat = h_cols * nx + h_rows  # where each nonzero is in the column-major dense matrix
        x, g = ca.Sparsity.dense(nx, 1), ca.Sparsity.dense(ng, 1)
        self._kept = []  # the derivative Callbacks must outlive CasADi's use of them
        owner = self

        def hessian(arg):
            jacobian = problem.jacobian(arg[0])
            return [problem.hessian(arg[0], arg[2]).reshape(-1, order='F')[h_flat], (),
                    jacobian[self._transposed]]

        class Reverse(_Callback):
            def has_jacobian(self):
                return True

            def has_jac_sparsity(self, oind, iind):
                return True

            def get_jac_sparsity(self, oind, iind, symmetric):
                return (hessian_sparsity, ca.Sparsity(nx, ng), transposed)[iind]

            def get_jacobian(self, name, inames, onames, opts):
                return owner._keep(_Callback(
                    name, [x, g, g, x], [hessian_sparsity, ca.Sparsity(nx, ng), transposed],
                    hessian, opts))

        class Value(_Callback):
            def has_jacobian(self):
                return True

            def get_jacobian(self, name, inames, onames, opts):
                return owner._keep(_Callback(name, [x, g], [owner.jacobian_sparsity],
                                             lambda arg: [problem.jacobian(arg[0])], opts))

            def has_jac_sparsity(self, oind, iind):
                return True

            def get_jac_sparsity(self, oind, iind, symmetric):
                return owner.jacobian_sparsity

            def has_reverse(self, nadj):
                return nadj == 1

            def get_reverse(self, nadj, name, inames, onames, opts):
                return owner._keep(Reverse(name, [x, g, g], [x], lambda arg: [
                    owner.gradient(arg[0], arg[2])], opts))

        self.function = Value(name, [x], [g], lambda arg: [problem.value(arg[0])], {})

    def _keep(self, callback):
        self._kept.append(callback)
        return callback

    def gradient(self, x, lam):
        """(∂u/∂x)ᵀ·λ."""
        rows, cols = self.problem.sparsity()
        return np.bincount(cols, self.problem.jacobian(x) * lam[rows],
                           minlength=self.problem.x_size)
