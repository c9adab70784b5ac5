//! Message types shared by the kernel, the bridge and its clients.
//!
//! - [`shm`]: `#[repr(C)]`, fixed-capacity, `Copy` payloads for shared memory (iceoryx2): the
//!   jar state, a ball frame of up to [`shm::BALL_CAPACITY`] balls, the dissipation window, and
//!   the rpm request and its acknowledgement. Each carries a stable type name
//!   ([`shm::TypeName`]); with the `iceoryx2` feature they derive `ZeroCopySend` with that name.
//!   A reader in another language declares the same layout (see `tests/interop/` for Python
//!   `ctypes` mirrors) and the same type name.
//! - [`ros`] (feature `ros`): serde structs of the ROS 2 messages the bridge speaks, field for
//!   field in `.msg` order, and of our own `millstone_msgs` (interface files in
//!   `msgs/ros/millstone_msgs/`).
//!
//! - [`text`]: where in a text file an error is (line and column) and a quoted value kept on
//!   one line, for the lab's and the bridge's error messages.
//!
//! The crate is `#![no_std]`; the `alloc` feature (implied by `ros`) adds what needs strings.
#![no_std]
#![deny(unsafe_code)]
// Units are written in brackets, [m], [s] (as in the kernel), which rustdoc reads as links.
#![allow(rustdoc::broken_intra_doc_links)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod shm;
pub mod text;

#[cfg(feature = "ros")]
pub mod ros;
