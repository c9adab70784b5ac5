//! Message types shared by the kernel, the bridge and its clients.
#![no_std]
