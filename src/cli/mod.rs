//! The commands: each one's arguments and handler, in a file of its own; what they share in
//! [`common`] and [`parse`].

pub mod bench;
pub mod common;
pub mod dataset;
pub mod identify;
pub mod inspect;
pub mod mapping_report;
pub mod mapping_study;
pub mod new_scenario;
pub mod parse;
pub mod render;
pub mod reproduce;
pub mod run;
pub mod sweep;
pub mod sweep_merge;
pub mod train;
pub mod tune;
pub mod tune_pd;
