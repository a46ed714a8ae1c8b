//! `lightsum bench` and the debug views, through the binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn lightsum(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lightsum"))
        .args(args)
        .env("LIGHTSUM_VALIDATION", "sync")
        .output()
        .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_file(&p);
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bench_writes_json_csv_and_plot() {
    let (json, csv, plot) = (tmp("b.json"), tmp("b.csv"), tmp("b.svg"));
    let o = lightsum(&[
        "bench",
        "--lights",
        "64,512",
        "--resolution",
        "64x48,48x32",
        "--culling",
        "naive,tiled,clustered",
        "--distribution",
        "uniform,clustered",
        "--frames",
        "2",
        "--warmup",
        "1",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("validation:"), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let records = report["records"].as_array().unwrap();
    assert_eq!(records.len(), 2 * 2 * 3 * 2, "one record per configuration");
    assert!(report["roofline_gflops"].as_f64().unwrap() > 0.0);
    for key in ["device", "driver", "vulkan", "build"] {
        assert!(!report[key].as_str().unwrap().is_empty(), "{key}");
    }
    for r in records {
        let lights = r["lights"].as_u64().unwrap();
        let mean = r["mean_lights_per_pixel"].as_f64().unwrap();
        let max = r["max_lights_per_pixel"].as_u64().unwrap();
        assert!(
            r["frame_ms"]["min"].as_f64().unwrap() <= r["frame_ms"]["median"].as_f64().unwrap()
        );
        assert!(
            r["frame_ms"]["median"].as_f64().unwrap() <= r["frame_ms"]["p95"].as_f64().unwrap()
        );
        assert!(r["pairs_per_second"].as_f64().unwrap() > 0.0);
        if r["culling"] == "naive" {
            assert_eq!(max, lights, "naive sums every light");
            assert!((mean - lights as f64).abs() < 1e-9);
        } else {
            assert!(max <= lights && r["list_entries"].as_u64().unwrap() > 0);
        }
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        lightsum::bench::CSV_COLUMNS.join(",")
    );
    assert_eq!(lines.count(), records.len());
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.starts_with("<svg")
            && svg.contains("naive 64x48 uniform")
            && svg.contains("clustered 48x32 clustered")
    );
}

#[test]
fn bench_rejects_bad_sweeps() {
    for (args, needle) in [
        (vec!["--resolution", "0x5"], "0x5"),
        (vec!["--lights", "0"], "--lights"),
        (vec!["--culling", "magic"], "magic"),
        (vec!["--plot", "/tmp/x.png"], ".svg"),
        (vec!["--epsilon", "0"], "--epsilon"),
        (vec!["--json", "/no/such/dir/b.json"], "folder"),
    ] {
        let mut all = vec![
            "bench",
            "--lights",
            "8",
            "--resolution",
            "8x8",
            "--frames",
            "1",
        ];
        all.extend(args.iter().copied());
        let o = lightsum(&all);
        assert_eq!(o.status.code(), Some(2), "{all:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{all:?}: {}", stderr(&o));
    }
}

#[test]
fn views_and_culling_from_the_command_line() {
    let count = tmp("count.png");
    let o = lightsum(&[
        "render",
        "--lights",
        "3000",
        "--culling",
        "clustered",
        "--view",
        "light-count",
        "-o",
        count.to_str().unwrap(),
        "--width",
        "96",
        "--height",
        "54",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&count).unwrap().to_rgb8();
    assert_eq!(
        img.dimensions(),
        (96, 54 + 28),
        "the heat map has a legend strip"
    );
    let distinct: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 20, "a heat map, not a flat image");
    for view in ["position", "normal", "material", "depth"] {
        let out = tmp(&format!("{view}.png"));
        let o = lightsum(&[
            "render",
            "--view",
            view,
            "-o",
            out.to_str().unwrap(),
            "--width",
            "64",
            "--height",
            "36",
        ]);
        assert!(o.status.success(), "{view}: {}", stderr(&o));
        let img = image::open(&out).unwrap().to_rgb8();
        let distinct: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        assert!(distinct.len() > 5, "{view}: {} colours", distinct.len());
    }
    let o = lightsum(&[
        "render",
        "--view",
        "depth",
        "-o",
        tmp("d.exr").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = lightsum(&[
        "render",
        "--epsilon",
        "-1",
        "--culling",
        "tiled",
        "-o",
        tmp("e.png").to_str().unwrap(),
        "--width",
        "8",
        "--height",
        "8",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}
