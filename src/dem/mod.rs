//! The bonded discrete element solver (in progress).
