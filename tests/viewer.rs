//! The demo's index.html, opened from the folder in headless Chromium: it draws, the
//! characters move between two times, and the page reports no errors. Needs Debian's
//! `chromium` (.ci/run installs it); skipped with a reason when absent, except under CI.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

use std::path::Path;
use std::process::Command;

fn chromium_args(profile: &Path) -> Vec<String> {
    [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--no-first-run",
        "--disable-sync",
        "--window-size=920,660",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([format!("--user-data-dir={}", profile.display())])
    .collect()
}

/// RGB pixels of a screenshot (alpha dropped).
fn screenshot(url: &str, out: &Path, profile: &Path) -> Vec<u8> {
    let st = Command::new("chromium")
        .args(chromium_args(profile))
        .arg(format!("--screenshot={}", out.display()))
        .arg(url)
        .output()
        .unwrap();
    common::assert_success(&st, "chromium");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(out).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (920, 660));
    buf.truncate(info.buffer_size());
    let stride = match info.color_type {
        png::ColorType::Rgba => 4,
        png::ColorType::Rgb => 3,
        other => panic!("unexpected PNG colour type {other:?}"),
    };
    buf.chunks(stride)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect()
}

#[test]
fn viewer_draws_and_moves_in_headless_chromium() {
    if !common::chromium_available() {
        return;
    }
    let tmp = common::TempDir::new("viewer");
    let demo = tmp.0.join("demo");
    assert!(common::run_demo(&demo).contains("index.html"));
    let page = demo.join("index.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "the page loads nothing from the network"
    );
    let profile = tmp.0.join("profile");
    let url = |t: f64| format!("file://{}#scenario=movie7&t={t}&paused=1", page.display());
    // The page drew, and recorded no errors.
    let dom = Command::new("chromium")
        .args(chromium_args(&profile))
        .arg("--dump-dom")
        .arg(url(1.0))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(
        dom.contains("data-status=\"drawn\""),
        "page did not draw: {}",
        &dom[..dom.len().min(300)]
    );
    assert!(
        dom.contains("data-errors=\"\""),
        "page errors: {}",
        dom.split("data-errors=")
            .nth(1)
            .unwrap_or("")
            .chars()
            .take(300)
            .collect::<String>()
    );
    let a = screenshot(&url(1.0), &tmp.0.join("a.png"), &profile);
    let b = screenshot(&url(4.0), &tmp.0.join("b.png"), &profile);
    // The 3-D view: below the toolbar, above the dispersion plot.
    // Character strokes are saturated or dark; the background and grid are light grey (the
    // camera follows the group, so the grid moves too: only character pixels count).
    let is_character = |img: &[u8], i: usize| {
        let (r, g, bl) = (img[i] as i32, img[i + 1] as i32, img[i + 2] as i32);
        (r - g).abs() + (g - bl).abs() + (r - bl).abs() > 60 || r + g + bl < 200
    };
    let (mut coloured, mut changed) = (0, 0);
    for y in 40..470 {
        for x in 0..900 {
            let i = (y * 920 + x) * 3;
            if is_character(&a, i) {
                coloured += 1;
            }
            if (is_character(&a, i) || is_character(&b, i))
                && (0..3).any(|c| (a[i + c] as i32 - b[i + c] as i32).abs() > 40)
            {
                changed += 1;
            }
        }
    }
    eprintln!("character pixels {coloured}, pixels changed between t = 1 s and 4 s: {changed}");
    assert!(coloured > 500, "characters drawn: {coloured} pixels");
    assert!(changed > 500, "characters moved: {changed} pixels changed");
}
