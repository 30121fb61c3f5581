//! Bayesian optimisation (SPEC §5.1). Being implemented.
