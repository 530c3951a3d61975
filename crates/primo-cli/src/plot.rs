//! A small SVG line/scatter chart writer (no dependencies): axes with "nice" ticks, several
//! series (solid, dashed, dotted or star markers), a legend that draws each series as the plot
//! does. The x axis spans exactly the data (ticks at "nice" values inside it); the y axis is
//! rounded out to the next tick.

use std::fmt::Write as _;

/// How a series is drawn.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A solid polyline.
    Line,
    /// A dashed polyline.
    Dashed,
    /// A dotted polyline.
    Dotted,
    /// Star-like markers (the paper's simulation points).
    Markers,
}

/// One series.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
    /// Colour index into the palette.
    pub colour: usize,
}

/// A chart.
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
}

/// Ten distinct colours (the "tab10" set): series 0-9 never share one.
const PALETTE: [&str; 10] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2",
    "#bcbd22", "#7f7f7f",
];

/// Relative slack when rounding an axis end to a tick (so that 30.000000000000004 s of data
/// does not get an axis to 35 s).
const TICK_SLACK: f64 = 1e-9;

/// The five-armed star drawn for [`Style::Markers`], centred on `(x, y)`.
fn star(x: f64, y: f64, c: &str) -> String {
    format!(
        r#"<path d="M{x:.1} {y:.1}l0 -5m0 5l4.8 -1.5m-4.8 1.5l3 4m-3 -4l-3 4m3 -4l-4.8 -1.5" stroke="{c}" stroke-width="1.4" fill="none"/>"#
    )
}

/// The SVG dash pattern of a line style.
fn dash(style: Style) -> &'static str {
    match style {
        Style::Dashed => r#" stroke-dasharray="6 4""#,
        Style::Dotted => r#" stroke-dasharray="1.5 3""#,
        Style::Line | Style::Markers => "",
    }
}

fn nice_step(range: f64, target: usize) -> f64 {
    let raw = range / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let nice = if f < 1.5 {
        1.0
    } else if f < 3.0 {
        2.0
    } else if f < 7.0 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

fn fmt_tick(v: f64, step: f64) -> String {
    // A tick at (a rounding error from) zero prints as "0", never "-0".
    let v = if v.abs() < step * TICK_SLACK { 0.0 } else { v };
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.decimals$}")
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Chart {
    /// Render to SVG text.
    pub fn to_svg(&self) -> String {
        let (w, h) = (720.0, 460.0);
        let (ml, mr, mt, mb): (f64, f64, f64, f64) = (70.0, 190.0, 40.0, 55.0);
        let pts = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in pts {
            x0 = x0.min(p.0);
            x1 = x1.max(p.0);
            y0 = y0.min(p.1);
            y1 = y1.max(p.1);
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 - x0 < 1e-12 {
            x1 = x0 + 1.0;
        }
        if y1 - y0 < 1e-12 {
            y1 = y0 + 1.0;
        }
        let xs = nice_step(x1 - x0, 6);
        let ys = nice_step(y1 - y0, 6);
        // x: the data's own span; y: out to the next tick.
        let (y0, y1) = (
            (y0 / ys + TICK_SLACK).floor() * ys,
            (y1 / ys - TICK_SLACK).ceil() * ys,
        );
        // The legend column is as wide as its longest label.
        let longest = self
            .series
            .iter()
            .map(|s| s.label.chars().count())
            .max()
            .unwrap_or(0);
        let mr = mr.max(42.0 + 7.0 * longest as f64);
        let w = w - 190.0 + mr;
        let pw = w - ml - mr;
        let ph = h - mt - mb;
        let sx = |x: f64| ml + (x - x0) / (x1 - x0) * pw;
        let sy = |y: f64| mt + ph - (y - y0) / (y1 - y0) * ph;
        let mut o = String::new();
        let _ = writeln!(
            o,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(o, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
        let _ = writeln!(
            o,
            r#"<text x="{}" y="24" text-anchor="middle" font-size="15">{}</text>"#,
            ml + pw / 2.0,
            esc(&self.title)
        );
        // Grid and ticks (x ticks: the multiples of the step inside the data's span).
        let mut x = (x0 / xs - TICK_SLACK).ceil() * xs;
        while x <= x1 + xs * TICK_SLACK {
            let px = sx(x);
            let _ = writeln!(
                o,
                r##"<line x1="{px:.1}" y1="{mt}" x2="{px:.1}" y2="{:.1}" stroke="#e5e5e5"/><text x="{px:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
                mt + ph,
                mt + ph + 16.0,
                fmt_tick(x, xs)
            );
            x += xs;
        }
        let mut y = y0;
        while y <= y1 + ys * 1e-9 {
            let py = sy(y);
            let _ = writeln!(
                o,
                r##"<line x1="{ml}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="#e5e5e5"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
                ml + pw,
                ml - 6.0,
                py + 4.0,
                fmt_tick(y, ys)
            );
            y += ys;
        }
        let _ = writeln!(
            o,
            r#"<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
        );
        let _ = writeln!(
            o,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            ml + pw / 2.0,
            h - 12.0,
            esc(&self.x_label)
        );
        let _ = writeln!(
            o,
            r#"<text transform="translate(18 {}) rotate(-90)" text-anchor="middle">{}</text>"#,
            mt + ph / 2.0,
            esc(&self.y_label)
        );
        for (i, s) in self.series.iter().enumerate() {
            let c = PALETTE[s.colour % PALETTE.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|p| (sx(p.0), sy(p.1)))
                .collect();
            match s.style {
                Style::Line | Style::Dashed | Style::Dotted => {
                    let dash = dash(s.style);
                    let path: Vec<String> = pts
                        .iter()
                        .map(|p| format!("{:.1},{:.1}", p.0, p.1))
                        .collect();
                    let _ = writeln!(
                        o,
                        r#"<polyline fill="none" stroke="{c}" stroke-width="1.6"{dash} points="{}"/>"#,
                        path.join(" ")
                    );
                }
                Style::Markers => {
                    for p in &pts {
                        let _ = writeln!(o, "{}", star(p.0, p.1, c));
                    }
                }
            }
            let ly = mt + 14.0 + 18.0 * i as f64;
            let lx = ml + pw + 14.0;
            let sample = match s.style {
                Style::Markers => star(lx + 11.0, ly - 4.0, c),
                Style::Line | Style::Dashed | Style::Dotted => format!(
                    r#"<line x1="{lx}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{c}" stroke-width="1.6"{}/>"#,
                    ly - 4.0,
                    lx + 22.0,
                    ly - 4.0,
                    dash(s.style)
                ),
            };
            let _ = writeln!(
                o,
                r#"{sample}<text x="{:.1}" y="{ly:.1}">{}</text>"#,
                lx + 28.0,
                esc(&s.label)
            );
        }
        o.push_str("</svg>\n");
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(label: &str, points: Vec<(f64, f64)>, style: Style, colour: usize) -> Series {
        Series {
            label: label.into(),
            points,
            style,
            colour,
        }
    }

    fn chart(series: Vec<Series>) -> Chart {
        Chart {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series,
        }
    }

    /// The legend draws a marker series with the plot's star, not a dot.
    #[test]
    fn legend_draws_each_series_own_marker() {
        let svg = chart(vec![
            series("measured", vec![(0.0, 1.0), (1.0, 2.0)], Style::Markers, 0),
            series("bound", vec![(0.0, 0.0), (1.0, 1.0)], Style::Dotted, 1),
        ])
        .to_svg();
        assert!(!svg.contains("<circle"), "{svg}");
        // Two stars in the plot, one in the legend.
        assert_eq!(svg.matches("l3 4m-3 -4l-3 4").count(), 3);
        // The dotted series is dotted in the plot and in the legend.
        assert_eq!(svg.matches(r#"stroke-dasharray="1.5 3""#).count(), 2);
    }

    /// Nine (and ten) series get distinct colours.
    #[test]
    fn ten_series_ten_colours() {
        let svg = chart(
            (0..10)
                .map(|i| {
                    series(
                        &format!("movie{}", i + 1),
                        vec![(0.0, i as f64), (1.0, i as f64 + 1.0)],
                        Style::Line,
                        i,
                    )
                })
                .collect(),
        )
        .to_svg();
        let colours: std::collections::BTreeSet<&str> = svg
            .match_indices("<polyline fill=\"none\" stroke=\"")
            .map(|(at, m)| &svg[at + m.len()..at + m.len() + 7])
            .collect();
        assert_eq!(colours.len(), 10, "{colours:?}");
    }

    /// The x axis ends where the data ends, also when the last time is a rounding error
    /// above a tick.
    #[test]
    fn x_axis_ends_at_the_data() {
        // 30 s of 60 Hz frames whose clock ends one ulp above (or a little below) 30 s.
        for end in [30f64.next_up(), 29.999999999999577] {
            let mut points: Vec<(f64, f64)> = (0..1800).map(|i| (i as f64 / 60.0, -1.0)).collect();
            points.push((end, -1.0));
            let svg = chart(vec![series("a", points, Style::Line, 0)]).to_svg();
            check_thirty_seconds(&svg);
        }
        // Data that end between ticks: the axis still ends at the data, after the last tick.
        let svg = chart(vec![series(
            "b",
            vec![(0.0, 0.0), (32.0, 1.0)],
            Style::Line,
            0,
        )])
        .to_svg();
        assert!(svg.contains(">30<") && !svg.contains(">35<"), "{svg}");
        assert!(svg.contains("530.0,"), "{svg}");
    }

    fn check_thirty_seconds(svg: &str) {
        let ticks: Vec<&str> = svg
            .split("text-anchor=\"middle\">")
            .skip(1)
            .map(|t| &t[..t.find('<').unwrap()])
            .collect();
        assert!(ticks.contains(&"30") && !ticks.contains(&"35"), "{ticks:?}");
        assert_eq!(ticks[0], "0", "{ticks:?}");
        // The plot's right edge is the last sample: x = 70 + 460.
        assert!(
            svg.contains(r#"points="70.0,"#) && svg.contains("530.0,"),
            "{svg}"
        );
    }
}
