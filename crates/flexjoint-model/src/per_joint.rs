//! A per-joint value given as one number (the same for every joint) or a list.

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::ValueError;

/// One number for every joint, or one per joint.
#[derive(Debug, Clone, PartialEq)]
pub enum PerJoint {
    /// The same value for all joints.
    All(f64),
    /// One value per joint, in generalized-coordinate order.
    Each(Vec<f64>),
}

impl Default for PerJoint {
    fn default() -> Self {
        PerJoint::All(0.0)
    }
}

impl PerJoint {
    /// Expands to `dof` values.
    ///
    /// # Errors
    /// A [`ValueError`] about `key`,
    /// `"<key>: expected <dof> values (one per joint) or a single number, got <n>"`,
    /// for a list of the wrong length.
    pub fn expand(&self, key: &str, dof: usize) -> Result<Vec<f64>, ValueError> {
        match self {
            PerJoint::All(v) => Ok(vec![*v; dof]),
            PerJoint::Each(v) if v.len() == dof => Ok(v.clone()),
            PerJoint::Each(v) => Err(ValueError::new(
                key,
                format!(
                    "expected {dof} values (one per joint) or a single number, got {}",
                    v.len()
                ),
            )),
        }
    }
}

impl Serialize for PerJoint {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            PerJoint::All(v) => s.serialize_f64(*v),
            PerJoint::Each(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for PerJoint {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = PerJoint;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or a list of numbers")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<PerJoint, E> {
                Ok(PerJoint::All(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<PerJoint, E> {
                #[allow(clippy::cast_precision_loss)]
                Ok(PerJoint::All(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<PerJoint, E> {
                #[allow(clippy::cast_precision_loss)]
                Ok(PerJoint::All(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<PerJoint, A::Error> {
                let mut out = Vec::new();
                while let Some(x) = seq.next_element::<Number>()? {
                    out.push(x.0);
                }
                Ok(PerJoint::Each(out))
            }
        }
        d.deserialize_any(V)
    }
}

/// A number that may be written as an integer.
struct Number(f64);

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Number;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Number, E> {
                Ok(Number(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Number, E> {
                #[allow(clippy::cast_precision_loss)]
                Ok(Number(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Number, E> {
                #[allow(clippy::cast_precision_loss)]
                Ok(Number(v as f64))
            }
        }
        d.deserialize_any(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_list_of_the_wrong_length_names_the_key() {
        assert_eq!(PerJoint::All(2.0).expand("k", 3), Ok(vec![2.0; 3]));
        assert_eq!(
            PerJoint::Each(vec![1.0, 2.0]).expand("k", 2),
            Ok(vec![1.0, 2.0])
        );
        let e = PerJoint::Each(vec![1.0, 2.0])
            .expand("controller.kp", 3)
            .unwrap_err();
        assert_eq!(e.key, "controller.kp");
        assert_eq!(e.value, None);
        assert_eq!(
            e.to_string(),
            "controller.kp: expected 3 values (one per joint) or a single number, got 2"
        );
    }
}
