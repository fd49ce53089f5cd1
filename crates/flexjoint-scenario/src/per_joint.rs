//! A per-joint value given as one number (the same for every joint) or a
//! list; the type lives in the model crate beside the robot files.

pub use flexjoint_model::PerJoint;
