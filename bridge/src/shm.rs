//! The bridge's iceoryx2 services (shared memory, zero-copy), owned by the kernel thread:
//!
//! | service | pattern | payload |
//! | --- | --- | --- |
//! | `<prefix>/ball_frame` | publish–subscribe | [`BallFrame`] every k steps, written in place |
//! | `<prefix>/jar_state` | publish–subscribe | [`JarState`] with each ball frame |
//! | `<prefix>/dissipation` | publish–subscribe | [`DissipationWindow`] at each window sample |
//! | `<prefix>/rpm` | request–response | [`RpmRequest`] → [`RpmAck`] |
//!
//! Each service allows one publisher (one server for `rpm`): a second bridge on the same
//! prefix fails at start with an error that says so. A slow or crashed subscriber never blocks
//! the kernel: samples it cannot take are discarded for it.

use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::server::ServerCreateError;
use millstone_msgs::shm::{BallFrame, DissipationWindow, JarState, RpmAck, RpmRequest};

/// Subscribers (and clients) a service admits.
pub const MAX_SUBSCRIBERS: usize = 16;

#[derive(Debug, thiserror::Error)]
pub enum ShmError {
    #[error("iceoryx2: {0}")]
    Setup(String),
    #[error(
        "iceoryx2 service '{service}' already has its one {port} (another millstone-bridge with the same \
         shm.service_prefix is running); stop it or choose another prefix"
    )]
    Taken { service: String, port: &'static str },
}

fn setup(what: impl std::fmt::Display, e: impl std::fmt::Debug) -> ShmError {
    ShmError::Setup(format!("{what}: {e:?}"))
}

/// The ports of one bridge.
pub struct ShmPorts {
    node: Node<ipc::Service>,
    frames: iceoryx2::port::publisher::Publisher<ipc::Service, BallFrame, ()>,
    jar: iceoryx2::port::publisher::Publisher<ipc::Service, JarState, ()>,
    dissipation: iceoryx2::port::publisher::Publisher<ipc::Service, DissipationWindow, ()>,
    rpm: iceoryx2::port::server::Server<ipc::Service, RpmRequest, (), RpmAck, ()>,
    pub names: Vec<String>,
    /// Samples that could not be loaned or sent (counted, never fatal).
    pub send_failures: u64,
}

fn service_name(prefix: &str, base: &str) -> Result<(String, ServiceName), ShmError> {
    let s = format!("{prefix}/{base}");
    let n = ServiceName::new(&s).map_err(|e| setup(format!("service name '{s}'"), e))?;
    Ok((s, n))
}

impl ShmPorts {
    pub fn open(prefix: &str) -> Result<ShmPorts, ShmError> {
        set_log_level_from_env_or(LogLevel::Error);
        // The bridge handles SIGINT/SIGTERM itself (final results, checkpoint).
        let node = NodeBuilder::new()
            .name(&NodeName::new("millstone-bridge").map_err(|e| setup("node name", e))?)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| setup("node", e))?;
        // A bridge killed earlier may still hold the publisher slots: free what dead nodes left.
        let _ = node.try_cleanup_dead_nodes();
        let mut names = Vec::new();

        macro_rules! publisher {
            ($t:ty, $base:literal, $history:expr) => {{
                let (s, n) = service_name(prefix, $base)?;
                let svc = node
                    .service_builder(&n)
                    .publish_subscribe::<$t>()
                    .max_publishers(1)
                    .max_subscribers(MAX_SUBSCRIBERS)
                    .history_size($history)
                    .subscriber_max_buffer_size(4)
                    .open_or_create()
                    .map_err(|e| setup(format!("service '{s}'"), e))?;
                let p = svc
                    .publisher_builder()
                    .backpressure_strategy(BackpressureStrategy::DiscardData)
                    .max_loaned_samples(2)
                    .create()
                    .map_err(|e| match e {
                        PublisherCreateError::ExceedsMaxSupportedPublishers => {
                            ShmError::Taken { service: s.clone(), port: "publisher" }
                        }
                        e => setup(format!("publisher of '{s}'"), e),
                    })?;
                names.push(s);
                p
            }};
        }
        let frames = publisher!(BallFrame, "ball_frame", 1);
        let jar = publisher!(JarState, "jar_state", 1);
        let dissipation = publisher!(DissipationWindow, "dissipation", 1);

        let (s, n) = service_name(prefix, "rpm")?;
        let svc = node
            .service_builder(&n)
            .request_response::<RpmRequest, RpmAck>()
            .max_servers(1)
            .max_clients(MAX_SUBSCRIBERS)
            .open_or_create()
            .map_err(|e| setup(format!("service '{s}'"), e))?;
        let rpm = svc.server_builder().create().map_err(|e| match e {
            ServerCreateError::ExceedsMaxSupportedServers => ShmError::Taken { service: s.clone(), port: "server" },
            e => setup(format!("server of '{s}'"), e),
        })?;
        names.push(s);
        Ok(ShmPorts { node, frames, jar, dissipation, rpm, names, send_failures: 0 })
    }

    /// Publishes the ball frame, written straight into the loaned shared-memory sample.
    pub fn publish_frame(&mut self, write: impl FnOnce(&mut BallFrame)) {
        match self.frames.loan_uninit() {
            Ok(mut sample) => {
                let p = sample.payload_mut().as_mut_ptr();
                // SAFETY: every bit pattern of zeros is a valid BallFrame (u64 and f64 fields
                // only), so zeroing initialises the sample in place; `write` then fills it.
                let sample = unsafe {
                    core::ptr::write_bytes(p, 0, 1);
                    write(&mut *p);
                    sample.assume_init()
                };
                if sample.send().is_err() {
                    self.send_failures += 1;
                }
            }
            Err(_) => self.send_failures += 1,
        }
    }

    pub fn publish_jar(&mut self, s: JarState) {
        if self.jar.send_copy(s).is_err() {
            self.send_failures += 1;
        }
    }

    pub fn publish_dissipation(&mut self, w: DissipationWindow) {
        if self.dissipation.send_copy(w).is_err() {
            self.send_failures += 1;
        }
    }

    /// Answers every pending rpm request with `decide(request)`.
    pub fn serve_rpm(&mut self, mut decide: impl FnMut(&RpmRequest) -> RpmAck) {
        loop {
            match self.rpm.receive() {
                Ok(Some(active)) => {
                    let ack = decide(active.payload());
                    if active.send_copy(ack).is_err() {
                        self.send_failures += 1;
                    }
                }
                Ok(None) => break,
                Err(_) => {
                    self.send_failures += 1;
                    break;
                }
            }
        }
    }

    /// Frees resources of subscribers that died (call now and then).
    pub fn cleanup(&self) {
        let _ = self.node.try_cleanup_dead_nodes();
    }
}
