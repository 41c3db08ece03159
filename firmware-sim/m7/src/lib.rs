//! What the Cortex-M7 images share: the runtime a board support crate would supply ([`cm`]: vector
//! table, reset, semihosting, SysTick; an image names its `main` with [`entry!`]), the counted
//! device path ([`counts`], over `stgt_firmware`) and the counted signature check ([`verify`]).
//!
//! The counted code is compiled as each image's own, as it was when every image held its copy:
//! [`counts`]' functions are `#[inline]` and [`verify::run`] is generic (`stgt_firmware` says why),
//! and [`entry!`] writes the reset handler into the image.
#![no_std]

pub mod cm;
pub mod counts;
pub mod verify;
