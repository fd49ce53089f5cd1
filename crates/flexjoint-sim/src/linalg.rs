//! Small allocation-free dense linear algebra for the hot path (shared with
//! the observers and controllers through `flexjoint_model::linalg`).

pub use flexjoint_model::linalg::{
    cholesky_in_place, cholesky_solve_in_place, cholesky_substitute,
};
