//! Faults: a lost device, a hung device, memory running out and pipelines failing
//! to build come back as errors, leave nothing behind, and never panic.
//!
//! The faults are injected (`FaultInjection`) at the call that would fail on a
//! broken device or driver; the real call has run, so the teardown that follows can
//! be checked by the validation layer like any other.

use crate::common;

use common::*;
use lightsum::{
    ContextOptions, CullMode, Culling, Error, Fault, FaultInjection, RenderSettings, Renderer,
    Scene, Validation, ValidationLog,
};
use std::sync::Arc;

fn inject(fault: Fault, after: u32) -> Option<FaultInjection> {
    Some(FaultInjection { fault, after })
}

/// A device lost during any submission of a frame is an error, and the renderer
/// refuses further work instead of touching the lost device.
#[test]
fn device_loss_is_an_error_and_sticks() {
    let scene = Scene::single_sphere();
    let settings = RenderSettings::new(16, 16);
    for after in 0..3 {
        with_renderer(|r| {
            r.render(&scene, &settings).unwrap();
            r.inject_fault(inject(Fault::DeviceLost, after));
            let e = r.render(&scene, &settings).unwrap_err();
            assert!(matches!(e, Error::DeviceLost(_)), "after {after}: {e}");
            assert!(e.is_device_lost());
            assert!(e.to_string().contains("device was lost"), "{e}");
            // Lost stays lost, though the fault struck only once.
            let again = r.render(&scene, &settings).unwrap_err();
            assert!(matches!(again, Error::DeviceLost(_)), "{again}");
        });
    }
}

/// A fence that does not signal within the timeout is an error naming the work.
#[test]
fn a_hung_device_times_out_into_an_error() {
    with_renderer(|r| {
        let scene = Scene::single_sphere();
        r.inject_fault(inject(Fault::Timeout, 1));
        let e = r.render(&scene, &RenderSettings::new(16, 16)).unwrap_err();
        match &e {
            Error::Timeout { what, .. } => assert!(what.starts_with("frame"), "{e}"),
            other => panic!("expected a timeout, got {other}"),
        }
        assert!(e.to_string().contains("did not finish"), "{e}");
        assert!(r.render(&scene, &RenderSettings::new(16, 16)).is_err());
    });
}

/// Memory running out at each allocation of a scene upload and a frame, in turn:
/// each is an out-of-memory error, frees what the failed call had made, and the
/// renderer renders correctly afterwards.
#[test]
fn out_of_memory_at_every_allocation() {
    with_renderer(|r| {
        let scene = Scene::single_sphere();
        let sizes = [(24, 16), (16, 24)];
        let settings = |i: usize| RenderSettings {
            read_gbuffer: true,
            ..RenderSettings::new(sizes[i % 2].0, sizes[i % 2].1)
        };
        // A frame at each size first, so that both allocation counts are known.
        r.render(&scene, &settings(1)).unwrap();
        let steady = r.live_allocations();
        let expected = r.render(&scene, &settings(0)).unwrap();
        assert_eq!(r.live_allocations(), steady);
        let mut failures = 0;
        for after in 0.. {
            // The other size, so that targets are reallocated too.
            r.inject_fault(inject(Fault::OutOfMemory, after));
            match r.render(&scene, &settings(1)) {
                Err(e) => {
                    assert!(
                        matches!(e, Error::OutOfMemory(_)),
                        "allocation {after}: {e}"
                    );
                    assert!(e.to_string().contains("injected"), "{e}");
                    failures += 1;
                }
                Ok(_) => break,
            }
            r.inject_fault(None);
            assert!(r.live_allocations() <= steady, "allocation {after}: leaked");
            let f = r.render(&scene, &settings(0)).unwrap();
            assert_eq!(f.hdr, expected.hdr, "allocation {after}: a different image");
            assert_eq!(r.live_allocations(), steady, "allocation {after}");
        }
        // Scene (6) + targets (8) + culling buffers (7) + readbacks (7).
        assert!(failures >= 28, "only {failures} allocations were tried");
    });
}

/// A shader module failing to build at any point of renderer creation is an error,
/// and what was built before it is destroyed (validation reports any leak when the
/// device is destroyed).
#[test]
fn pipeline_failure_at_every_shader() {
    let mut failures = 0;
    for after in 0.. {
        let log = Arc::new(ValidationLog::default());
        let mut options = ContextOptions::from_env().unwrap();
        options.validation = Validation::Synchronization;
        options.validation_log = Some(log.clone());
        options.fault = inject(Fault::Pipeline, after);
        match Renderer::new(&options) {
            Err(e) => {
                assert!(matches!(e, Error::Vulkan { .. }), "shader {after}: {e}");
                assert!(e.to_string().contains("vkCreateShaderModule"), "{e}");
                failures += 1;
            }
            Ok(r) => drop(r),
        }
        assert_no_validation_messages(&log);
        if failures == after {
            break;
        }
    }
    assert!(failures >= 6, "only {failures} shaders");
}

/// The shade and far-field pipelines are built for each specialization on a frame's
/// first use of it, not with the renderer: a shader module failing there is an error
/// of that frame, and the same renderer then renders the frame as a fresh one does.
#[test]
fn pipeline_failure_at_a_variants_first_use() {
    let scene = Scene::single_sphere();
    let settings = RenderSettings {
        culling: Culling {
            mode: CullMode::Lightcuts,
            ..Culling::default()
        },
        ..RenderSettings::new(16, 16)
    };
    let expected = with_renderer(|r| r.render(&scene, &settings).unwrap());
    let mut failures = 0;
    for after in 0.. {
        let (first, again) = with_renderer(|r| {
            r.inject_fault(inject(Fault::Pipeline, after));
            let first = r.render(&scene, &settings);
            r.inject_fault(None);
            (first, r.render(&scene, &settings).unwrap())
        });
        assert_eq!(again.hdr, expected.hdr, "after failure {after}");
        match first {
            Err(e) => {
                assert!(matches!(e, Error::Vulkan { .. }), "shader {after}: {e}");
                assert!(e.to_string().contains("vkCreateShaderModule"), "{e}");
                failures += 1;
            }
            Ok(frame) => {
                assert_eq!(frame.hdr, expected.hdr);
                break;
            }
        }
    }
    // The shade pass's variant and the far field's.
    assert!(failures >= 2, "only {failures} variants");
}
