//! The larger commands' arguments and handlers, beside `main.rs`.

pub mod render;
