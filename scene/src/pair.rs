//! Strict two-component vectors for scene keys such as `gravity_m_s2 = [0.0, -9.81]`.
//! serde reads a `[f64; 2]` from the first two elements of a TOML array and ignores the
//! rest, so `[0, 0, 7]` would lose its third component silently; [`exact`] refuses any
//! other length, naming the count found.

use serde::de::{Deserializer, Error};
use serde::Deserialize;

/// Deserializes an array of exactly two numbers `[x, y]`.
pub fn exact<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    match v.as_slice() {
        &[x, y] => Ok([x, y]),
        _ => Err(D::Error::custom(format!(
            "expected two numbers [x, y] (the scenes are two-dimensional), found {}",
            v.len()
        ))),
    }
}

#[cfg(test)]
mod tests {
    #[derive(serde::Deserialize, Debug)]
    struct G {
        #[serde(deserialize_with = "super::exact")]
        g: [f64; 2],
    }

    #[test]
    fn only_two_components_are_accepted() {
        let ok: G = toml::from_str("g = [0.0, -9.81]").expect("two components");
        assert_eq!(ok.g, [0.0, -9.81]);
        for bad in ["g = [0.0, -9.81, 7.0]", "g = [1.0]", "g = []"] {
            let msg = toml::from_str::<G>(bad).expect_err(bad).to_string();
            assert!(msg.contains("expected two numbers"), "{bad}: {msg}");
        }
    }
}
