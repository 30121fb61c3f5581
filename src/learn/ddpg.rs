//! DDPG (SPEC §5.2). Being implemented.
