//! The larger commands' arguments and handlers, beside `main.rs`.

pub mod mapping_study;
pub mod render;
