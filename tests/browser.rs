//! The report page in a real browser: headless Chromium (Debian's `chromium`, installed by
//! `.ci/run`) opens `report.html` from `file://`, and the test checks that no error reaches
//! the console, that every chart has laid out with drawn series, that the 3-D view paints
//! the cell, and that the time slider, the controller selector and play move the arm to
//! where forward kinematics puts it.
//!
//! Without Chromium the test prints a SKIPPED line and returns, unless `RP_REQUIRE_BROWSER=1`
//! (set by `.ci/run` once Chromium is installed), in which case a missing browser fails.
//! Screenshots are kept in `target/tmp/report-browser/` for a person to look at.

mod browser_support;
mod report_support;

use std::io::Write as _;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use browser_support::{Browser, DEADLINE, decode_png, find_chromium};
use report_support::{paper_report, paper_robot, resampled, tracking_run};
use rp_planner::report::{frame_length_quantum, world_frames, write_html};
use serde_json::Value;

const WIDTH: u32 = 1280;
const HEIGHT: u32 = 900;
/// The shipped examples' joint-rate limit (rad/s; our choice, the paper names none).
const RATE_LIMIT: f64 = 0.25;

fn artifacts() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("report-browser");
    std::fs::create_dir_all(&dir).expect("artifact dir");
    dir
}

fn chromium_or_skip() -> Option<PathBuf> {
    let found = find_chromium();
    if found.is_none() {
        let required = std::env::var("RP_REQUIRE_BROWSER").is_ok_and(|v| v == "1");
        assert!(!required, "RP_REQUIRE_BROWSER=1 but no chromium found (set RP_CHROMIUM or install Debian's chromium)");
        // Straight to stderr: the test harness captures print!/eprint! of passing tests, and a
        // skip must be seen.
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: browser test: no `chromium` on PATH; install Debian's chromium package (.ci/run does) to run it"
        );
    }
    found
}

/// Pixels of an RGBA image that are clearly dark (links, joints, seam, text) and the number
/// of distinct colours (quantised to 5 bits per channel).
fn ink_and_colours(rgba: &[u8]) -> (usize, usize) {
    let mut colours = std::collections::HashSet::new();
    let mut ink = 0;
    for pixel in rgba.chunks_exact(4) {
        let luma = 0.299 * pixel[0] as f64 + 0.587 * pixel[1] as f64 + 0.114 * pixel[2] as f64;
        ink += usize::from(luma < 110.0);
        colours.insert((pixel[0] >> 3, pixel[1] >> 3, pixel[2] >> 3));
    }
    (ink, colours.len())
}

fn number(value: &Value) -> f64 {
    value.as_f64().unwrap_or_else(|| panic!("not a number: {value}"))
}

fn tool(state: &Value) -> [f64; 3] {
    [0, 1, 2].map(|k| number(&state["tool"][k]))
}

/// Waits until `expression` is true in the page.
fn wait_until(browser: &mut Browser, expression: &str) {
    let start = Instant::now();
    while browser.evaluate(expression).unwrap() != Value::Bool(true) {
        assert!(start.elapsed() < DEADLINE, "timed out waiting for `{expression}`");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn report_renders_and_the_slider_moves_the_arm() {
    let Some(chromium) = chromium_or_skip() else { return };
    let started = Instant::now();
    let robot = paper_robot();
    let mut runs = vec![
        tracking_run(&robot, "pinv", false, RATE_LIMIT),
        tracking_run(&robot, "projection", true, RATE_LIMIT),
    ];
    runs[1].smoothed = Some(resampled(&runs[1]));
    let dir = artifacts();
    let page = dir.join("report.html");
    write_html(&page, &paper_report(&robot, runs.clone())).unwrap();

    let mut browser = Browser::launch(&chromium, WIDTH, HEIGHT).unwrap();
    browser.open(&format!("file://{}", page.display())).unwrap();
    wait_until(&mut browser, "typeof window.rpViewer === 'object' && window.rpViewer.state().frames > 0");

    // Every chart is laid out and each of its series has drawn geometry.
    let charts = browser
        .evaluate(
            "Array.from(document.querySelectorAll('svg.chart')).map(svg => {
               const box = svg.getBoundingClientRect();
               const lengths = Array.from(svg.querySelectorAll('path.series')).map(p => p.getTotalLength());
               return { id: svg.id, width: box.width, height: box.height, lengths: lengths };
             })",
        )
        .unwrap();
    let charts = charts.as_array().unwrap();
    // No step is flagged, so there is no strip of flagged steps; one run is smoothed, so the
    // smoothing section has its two charts.
    assert_eq!(
        charts.len(),
        7 + 2 * robot.dof(),
        "manipulability, tilt, tracking, slack, smoothed time, seam deviation, solve time and two per joint"
    );
    for chart in charts {
        assert!(number(&chart["width"]) > 250.0 && number(&chart["height"]) > 150.0, "{chart}");
        let lengths = chart["lengths"].as_array().unwrap();
        // The smoothing charts draw the smoothed runs only (one here).
        let smoothing = chart["id"].as_str().is_some_and(|id| id.starts_with("chart-smoothing") || id == "chart-seam-deviation");
        assert!(lengths.len() >= if smoothing { 1 } else { runs.len() }, "{chart}");
        assert!(lengths.iter().all(|l| number(l) > 10.0), "a series of {} drew nothing: {chart}", chart["id"]);
    }

    // The page as a person sees it: not blank.
    let full = browser.screenshot(None).unwrap();
    std::fs::write(dir.join("page.png"), &full).unwrap();
    let (width, height, rgba) = decode_png(&full).unwrap();
    assert!(width >= WIDTH && height > HEIGHT, "full page {width}×{height}");
    let (ink, colours) = ink_and_colours(&rgba);
    assert!(ink > 20_000 && colours > 200, "page looks blank: {ink} dark pixels, {colours} colours");

    // The 3-D view paints the cell.
    let rect = browser
        .evaluate("(() => { const r = document.getElementById('viewer-canvas').getBoundingClientRect(); return [r.left + scrollX, r.top + scrollY, r.width, r.height]; })()")
        .unwrap();
    let clip = [0, 1, 2, 3].map(|k| number(&rect[k]));
    assert!(clip[2] > 600.0 && clip[3] > 400.0, "canvas size {clip:?}");
    let view_at_start = browser.screenshot(Some(clip)).unwrap();
    std::fs::write(dir.join("view-start.png"), &view_at_start).unwrap();
    let (_, _, start_pixels) = decode_png(&view_at_start).unwrap();
    let (ink, colours) = ink_and_colours(&start_pixels);
    assert!(ink > 2_000 && colours > 40, "3-D view looks empty: {ink} dark pixels, {colours} colours");

    // The slider moves the arm to the configuration of that step.
    let before = browser.evaluate("rpViewer.state()").unwrap();
    assert_eq!(before["step"], 0);
    let step = runs[0].len() * 3 / 4;
    browser
        .evaluate(&format!(
            "(() => {{ const s = document.getElementById('time-slider'); s.value = '{step}'; s.dispatchEvent(new Event('input')); }})()"
        ))
        .unwrap();
    let after = browser.evaluate("rpViewer.state()").unwrap();
    assert_eq!(after["step"], step);
    assert_eq!(number(&after["t"]), runs[0].t_s[step]);
    let expected = world_frames(&robot, &runs[0].q[step]).unwrap()[robot.dof()].translation.vector;
    let tolerance = frame_length_quantum(&robot);
    for k in 0..3 {
        assert!((tool(&after)[k] - expected[k]).abs() <= tolerance, "tool {:?} vs FK {expected:?}", tool(&after));
    }
    let moved = (0..3).map(|k| (tool(&after)[k] - tool(&before)[k]).powi(2)).sum::<f64>().sqrt();
    assert!(moved > 1.0, "the tool moved only {moved} in");
    let view_later = browser.screenshot(Some(clip)).unwrap();
    std::fs::write(dir.join("view-later.png"), &view_later).unwrap();
    let (_, _, later_pixels) = decode_png(&view_later).unwrap();
    let changed = start_pixels.chunks_exact(4).zip(later_pixels.chunks_exact(4)).filter(|(a, b)| a != b).count();
    assert!(changed > 1_000, "only {changed} pixels of the 3-D view changed");
    // Every line chart's time cursor follows.
    let cursors = browser
        .evaluate("Array.from(document.querySelectorAll('svg.line-chart line.cursor')).map(c => [c.getAttribute('visibility'), +c.getAttribute('x1'), +c.closest('svg').dataset.plotLeft, +c.closest('svg').dataset.plotRight])")
        .unwrap();
    for cursor in cursors.as_array().unwrap() {
        assert_eq!(cursor[0], "visible");
        let (x, left, right) = (number(&cursor[1]), number(&cursor[2]), number(&cursor[3]));
        assert!(x > left + 0.5 * (right - left) && x < right, "cursor {cursor}");
    }

    // The selector shows the other controller at the same time.
    browser
        .evaluate("(() => { const s = document.getElementById('controller-select'); s.value = '1'; s.dispatchEvent(new Event('change')); })()")
        .unwrap();
    let other = browser.evaluate("rpViewer.state()").unwrap();
    assert_eq!(other["controller"], "projection");
    assert_eq!(other["step"], step);
    let expected = world_frames(&robot, &runs[1].q[step]).unwrap()[robot.dof()].translation.vector;
    for k in 0..3 {
        assert!((tool(&other)[k] - expected[k]).abs() <= tolerance);
    }

    // Play advances the animation on its own.
    browser.evaluate("document.getElementById('time-slider').value = '0'; document.getElementById('time-slider').dispatchEvent(new Event('input')); document.getElementById('play-button').click()").unwrap();
    wait_until(&mut browser, "rpViewer.state().step > 5");
    browser.evaluate("document.getElementById('play-button').click()").unwrap();
    let paused = browser.evaluate("document.getElementById('play-button').textContent").unwrap();
    assert!(paused.as_str().unwrap().contains("Play"), "{paused}");

    // Orbiting with the mouse changes the view.
    let before_orbit = browser.screenshot(Some(clip)).unwrap();
    browser
        .evaluate(
            "(() => { const c = document.getElementById('viewer-canvas'); const r = c.getBoundingClientRect();
               const at = (type, x) => c.dispatchEvent(new PointerEvent(type, { clientX: r.left + x, clientY: r.top + 200, pointerId: 1, bubbles: true, buttons: 1 }));
               at('pointerdown', 300); at('pointermove', 380); at('pointerup', 380); })()",
        )
        .unwrap();
    let after_orbit = browser.screenshot(Some(clip)).unwrap();
    assert_ne!(decode_png(&before_orbit).unwrap().2, decode_png(&after_orbit).unwrap().2, "dragging did not orbit");

    let errors = browser.errors();
    assert!(errors.is_empty(), "console errors:\n{}", errors.join("\n"));
    drop(browser);
    println!(
        "browser test: {} charts, 3-D view checked; screenshots in {} ({:.1} s)",
        charts.len(),
        dir.display(),
        started.elapsed().as_secs_f64()
    );
}

#[test]
fn a_page_with_a_script_error_is_caught() {
    // The error collection itself must work, or "no console errors" proves nothing.
    let Some(chromium) = chromium_or_skip() else { return };
    let page = artifacts().join("broken.html");
    std::fs::write(&page, "<!DOCTYPE html><html><body><script>console.error('boom'); undefinedFunction();</script></body></html>").unwrap();
    let mut browser = Browser::launch(&chromium, 400, 300).unwrap();
    browser.open(&format!("file://{}", page.display())).unwrap();
    let start = Instant::now();
    while browser.errors().len() < 2 && start.elapsed() < DEADLINE {
        browser.evaluate("1").unwrap();
    }
    let errors = browser.errors();
    assert!(errors.iter().any(|e| e.contains("boom")), "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("undefinedFunction")), "{errors:?}");
}

#[test]
fn a_report_of_one_step_and_a_frozen_run_opens_without_errors() {
    let Some(chromium) = chromium_or_skip() else { return };
    let robot = paper_robot();
    let mut single = report_support::smooth_run(&robot, "single", 0, 1);
    single.position_error = vec![0.0];
    let mut frozen = report_support::smooth_run(&robot, "frozen", 1, 20);
    frozen.q = vec![frozen.q[0].clone(); 20];
    frozen.manipulability = vec![0.0; 20];
    let page = artifacts().join("degenerate.html");
    let mut input = paper_report(&robot, vec![single, frozen]);
    input.seam.clear();
    write_html(&page, &input).unwrap();
    let mut browser = Browser::launch(&chromium, WIDTH, HEIGHT).unwrap();
    browser.open(&format!("file://{}", page.display())).unwrap();
    wait_until(&mut browser, "typeof window.rpViewer === 'object' && window.rpViewer.state().frames > 0");
    browser.evaluate("document.getElementById('play-button').click(); rpViewer.setRun(1); rpViewer.setStep(19)").unwrap();
    assert_eq!(browser.evaluate("rpViewer.state().step").unwrap(), 19);
    let errors = browser.errors();
    assert!(errors.is_empty(), "console errors:\n{}", errors.join("\n"));
}

/// Every pair of texts of one chart whose laid-out boxes overlap (by more than half a pixel
/// each way), every text that sticks out of its chart, and per limit label its left edge and
/// the plot's right edge (screen px); and how many texts were measured.
const TEXT_LAYOUT: &str = "(() => {
  const overlaps = [], outside = [], limitLabels = [];
  let measured = 0;
  for (const svg of document.querySelectorAll('svg.chart')) {
    const chart = svg.getBoundingClientRect();
    const boxes = Array.from(svg.querySelectorAll('text')).filter(t => t.textContent.trim()).map(t => [t, t.getBoundingClientRect()]);
    measured += boxes.filter(([, b]) => b.width > 0 && b.height > 0).length;
    for (const [t, b] of boxes) {
      if (b.left < chart.left - 0.5 || b.right > chart.right + 0.5 || b.top < chart.top - 0.5 || b.bottom > chart.bottom + 0.5) outside.push(svg.id + ': ' + t.textContent);
    }
    for (let i = 0; i < boxes.length; i++) for (let j = i + 1; j < boxes.length; j++) {
      const [a, p] = boxes[i], [b, q] = boxes[j];
      const w = Math.min(p.right, q.right) - Math.max(p.left, q.left), h = Math.min(p.bottom, q.bottom) - Math.max(p.top, q.top);
      if (w > 0.5 && h > 0.5) overlaps.push(svg.id + ': ' + a.textContent + ' / ' + b.textContent);
    }
    const scale = chart.width / svg.viewBox.baseVal.width;
    const plotRight = chart.left + scale * +svg.dataset.plotRight;
    for (const label of svg.querySelectorAll('g.limit text')) limitLabels.push([svg.id, label.getBoundingClientRect().left, plotRight]);
  }
  return { overlaps, outside, limitLabels, measured };
})()";

#[test]
fn chart_texts_do_not_overlap_and_limit_labels_stay_out_of_the_plot() {
    let Some(chromium) = chromium_or_skip() else { return };
    let robot = paper_robot();
    // The projection scheme's gain puts joints on their rate limit: the rate charts draw
    // their limit lines, with the projection's series up against them.
    let mut runs = vec![tracking_run(&robot, "pinv", false, RATE_LIMIT), tracking_run(&robot, "projection", true, RATE_LIMIT)];
    runs[1].smoothed = Some(resampled(&runs[1]));
    let page = artifacts().join("text-layout.html");
    write_html(&page, &paper_report(&robot, runs)).unwrap();
    let mut browser = Browser::launch(&chromium, WIDTH, HEIGHT).unwrap();
    browser.open(&format!("file://{}", page.display())).unwrap();
    wait_until(&mut browser, "typeof window.rpViewer === 'object' && window.rpViewer.state().frames > 0");
    let layout = browser.evaluate(TEXT_LAYOUT).unwrap();
    assert!(number(&layout["measured"]) > 200.0, "texts laid out: {}", layout["measured"]);
    assert_eq!(layout["overlaps"].as_array().unwrap().len(), 0, "overlapping texts: {}", layout["overlaps"]);
    assert_eq!(layout["outside"].as_array().unwrap().len(), 0, "texts outside their chart: {}", layout["outside"]);
    let labels = layout["limitLabels"].as_array().unwrap();
    assert!(labels.len() >= 4, "limit labels drawn: {labels:?}");
    for label in labels {
        assert!(number(&label[1]) >= number(&label[2]), "a limit label inside the plot, where series cover it: {label}");
    }
    let errors = browser.errors();
    assert!(errors.is_empty(), "console errors:\n{}", errors.join("\n"));
}
