//! `lbm-service`: runs scenes.

fn main() {}
