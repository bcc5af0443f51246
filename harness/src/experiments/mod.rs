//! Experiments on the design and its guarantees (SPEC section 11: campaign, robustness,
//! bench, compare, falsify). [`falsify`]: the adversarial search for counterexamples
//! to the guarantee table.

pub mod falsify;
