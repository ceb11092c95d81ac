//! Everything quadtune shows a person: tables, the trajectory CSV, PNG
//! figures. Files are written through [`crate::fsutil`], so a reader never
//! sees half a file and an interrupted run leaves the previous file intact.
pub mod figures;
pub mod html;
pub mod plots;
pub mod table;
pub mod trajectory;
