//! Workspace-level tests that start the real `lbm-service` and `dem-adapter` processes.
//! The tests live in `tests/tests/`; this library holds what they share.
