"""The package's exceptions (plain Python classes, so they pickle across processes)."""


class ConvergenceError(RuntimeError):
    """A numerical failure: Newton, the continuation corrector or a time integration did not
    converge. The message carries the numbers (speed, iterations, residual)."""
