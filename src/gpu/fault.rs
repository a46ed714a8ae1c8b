//! Fault injection, for the tests of lightsum's error paths: a chosen call fails as
//! a broken device or driver would make it fail. Armed from
//! [`ContextOptions::fault`](super::ContextOptions::fault) or `LIGHTSUM_FAULT`
//! (`device-lost`, `out-of-memory`, `pipeline` or `timeout`, optionally `:N` to let
//! the first N such calls succeed).

use crate::error::{Error, Result};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

/// Which failure to inject.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// A fence wait returns `VK_ERROR_DEVICE_LOST`.
    DeviceLost,
    /// A device-memory allocation fails with out-of-memory.
    OutOfMemory,
    /// A shader module or pipeline fails to build.
    Pipeline,
    /// A fence wait runs past the fence timeout.
    Timeout,
}

/// A fault and how many matching calls succeed before it strikes (once).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FaultInjection {
    /// The failure.
    pub fault: Fault,
    /// Matching calls that succeed first.
    pub after: u32,
}

impl FaultInjection {
    /// Parses `kind[:after]` as in `LIGHTSUM_FAULT`.
    ///
    /// ```
    /// use lightsum::{Fault, FaultInjection};
    /// let f = FaultInjection::parse("out-of-memory:3")?;
    /// assert_eq!(f, FaultInjection { fault: Fault::OutOfMemory, after: 3 });
    /// assert!(FaultInjection::parse("gremlins").is_err());
    /// # Ok::<(), lightsum::Error>(())
    /// ```
    pub fn parse(s: &str) -> Result<Self> {
        let (kind, after) = s.split_once(':').unwrap_or((s, "0"));
        let fault = match kind {
            "device-lost" => Fault::DeviceLost,
            "out-of-memory" => Fault::OutOfMemory,
            "pipeline" => Fault::Pipeline,
            "timeout" => Fault::Timeout,
            other => {
                return Err(Error::invalid(
                    "LIGHTSUM_FAULT",
                    format!(
                        "`{other}` is not one of device-lost, out-of-memory, pipeline, timeout"
                    ),
                ))
            }
        };
        let after = after.parse().map_err(|_| {
            Error::invalid(
                "LIGHTSUM_FAULT",
                format!("`{after}` is not a count of calls"),
            )
        })?;
        Ok(Self { fault, after })
    }
}

/// The armed fault of one context.
#[derive(Debug, Default)]
pub(crate) struct FaultPlan {
    /// 1 + the `Fault` discriminant, 0 for none.
    fault: AtomicU32,
    /// Matching calls left before the fault strikes; u32::MAX once it has.
    left: AtomicU32,
}

impl FaultPlan {
    pub(crate) fn new(injection: Option<FaultInjection>) -> Self {
        let plan = Self::default();
        plan.arm(injection);
        plan
    }

    /// Replaces the armed fault (`None` disarms).
    pub(crate) fn arm(&self, injection: Option<FaultInjection>) {
        self.left
            .store(injection.map_or(u32::MAX, |i| i.after), Ordering::Relaxed);
        self.fault.store(
            injection.map_or(0, |i| i.fault as u32 + 1),
            Ordering::Relaxed,
        );
    }

    /// True when this call of kind `fault` is the one to fail.
    pub(crate) fn strikes(&self, fault: Fault) -> bool {
        if self.fault.load(Ordering::Relaxed) != fault as u32 + 1 {
            return false;
        }
        let mut left = self.left.load(Ordering::Relaxed);
        loop {
            if left == u32::MAX {
                return false;
            }
            let next = if left == 0 { u32::MAX } else { left - 1 };
            match self
                .left
                .compare_exchange(left, next, Ordering::Relaxed, Ordering::Relaxed)
            {
                Ok(_) => return left == 0,
                Err(now) => left = now,
            }
        }
    }

    /// The error a fence wait reports when a device-lost or timeout fault strikes.
    pub(crate) fn wait_fault(&self, what: &'static str, timeout: Duration) -> Option<Error> {
        if self.strikes(Fault::DeviceLost) {
            Some(Error::DeviceLost(what))
        } else if self.strikes(Fault::Timeout) {
            Some(Error::Timeout {
                what,
                seconds: timeout.as_secs_f64(),
            })
        } else {
            None
        }
    }
}
