//! Captured hand-object interactions brought in as demos: a capture dataset's sequence read as
//! its own loaders read it ([`hot3d`]), what each hand touches in each frame ([`contact`]), and
//! the demo of one frame ([`demo`]).

pub mod contact;
pub mod demo;
pub mod hot3d;
