//! Test support shared by the flexjoint workspace; a dev-dependency only,
//! never published.
//!
//! - [`alloc`]: a counting global allocator, to show that a hot path
//!   (plant step, observer update, controller compute, RNEA/CRBA) performs
//!   no heap allocation once its workspace is built;
//! - [`cli`]: spawning the command-line binary from an integration test and
//!   reading its output;
//! - [`temp`]: a scratch directory removed when dropped ([`TempDir`]).
//!
//! # Counting allocations
//! A `#[global_allocator]` must be declared in the test binary itself (a
//! library cannot install one for its users); [`count_allocations!`] is
//! that one line:
//!
//! ```ignore
//! flexjoint_testkit::count_allocations!();
//!
//! #[test]
//! fn step_does_not_allocate() {
//!     use flexjoint_testkit::allocations_during;
//!     // the counter counts
//!     assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 8]))) >= 1);
//!     let mut buffer = vec![0.0; 16];
//!     assert_eq!(allocations_during(|| buffer.fill(1.0)), 0);
//! }
//! ```
//!
//! Only the allocations of the thread that measures count, so the test
//! harness's own threads cannot disturb a measurement; keeping one `#[test]`
//! per binary is still the safest.

#![warn(missing_docs)]

pub mod alloc;
pub mod cli;
pub mod temp;

pub use alloc::{allocations_during, CountingAllocator};
pub use temp::TempDir;

/// The message of an error, checked to be one non-empty line (no `\n`,
/// `\r`, U+2028 or U+2029): the rule every error of flexjoint follows.
///
/// # Panics
/// When the message is empty or spans several lines.
pub fn one_line(e: &impl std::fmt::Display) -> String {
    let msg = e.to_string();
    assert!(!msg.is_empty(), "empty error message");
    assert!(
        !msg.contains(['\n', '\r', '\u{2028}', '\u{2029}']),
        "several lines: {msg:?}"
    );
    msg
}
