//! Drawing helpers over plotters: time-series panels with the paper's shading (DIB-active
//! intervals light red between dashed lines, disturbance phases grey), log-binned histograms,
//! and PNG output. Text uses DejaVu Sans embedded from the `dejavu` crate: no system fonts.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

pub type R<T> = Result<T, String>;
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

pub fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

pub const FONT: &str = "sans-serif";

/// Registers the embedded font once.
pub fn fonts() -> R<()> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| "the embedded DejaVu Sans font did not load".to_string())
    })
    .clone()
}

/// Colours of x, y, z (and roll, pitch, yaw).
pub const XYZ: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
];

/// One colour per cable / UAV.
pub fn palette(i: usize) -> RGBColor {
    const P: [RGBColor; 16] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
        RGBColor(57, 59, 121),
        RGBColor(173, 73, 74),
        RGBColor(99, 121, 57),
        RGBColor(206, 109, 189),
        RGBColor(132, 60, 57),
        RGBColor(0, 0, 0),
    ];
    P[i % P.len()]
}

pub struct Line {
    pub label: String,
    pub pts: Vec<(f64, f64)>,
    pub color: RGBColor,
    pub dashed: bool,
}

impl Line {
    pub fn new(label: &str, pts: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            label: label.into(),
            pts,
            color,
            dashed: false,
        }
    }

    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

#[derive(Default)]
pub struct Panel {
    pub title: String,
    pub y: String,
    pub lines: Vec<Line>,
    /// Horizontal reference lines (value, colour, label), drawn dashed.
    pub hlines: Vec<(f64, RGBColor, String)>,
    /// Shown in the middle when there is nothing to plot.
    pub note: Option<String>,
}

impl Panel {
    pub fn new(title: &str, y: &str) -> Self {
        Self {
            title: title.into(),
            y: y.into(),
            ..Default::default()
        }
    }
}

/// Intervals to shade on every time axis (s).
#[derive(Default, Clone, Copy)]
pub struct Bands<'a> {
    pub dib: &'a [(f64, f64)],
    pub phases: &'a [(f64, f64)],
}

/// Keeps at most ~`max` points: the min and the max of each bucket, in time order, so spikes
/// (a 46 N tension peak lasting 2 ms) survive.
pub fn decimate(pts: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
    let half = (max / 2).max(1);
    if pts.len() <= max {
        return pts;
    }
    let b = pts.len().div_ceil(half);
    let mut out = Vec::with_capacity(2 * half + 2);
    for chunk in pts.chunks(b) {
        let lo = chunk
            .iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .copied()
            .unwrap_or(chunk[0]);
        let hi = chunk
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .copied()
            .unwrap_or(chunk[0]);
        if lo.0 <= hi.0 {
            out.extend([lo, hi]);
        } else {
            out.extend([hi, lo]);
        }
    }
    out
}

fn y_range(p: &Panel) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for l in &p.lines {
        for &(_, y) in &l.pts {
            if y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
    }
    for (v, _, _) in &p.hlines {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-12 * hi.abs().max(lo.abs()).max(1e-9) {
        0.06 * span
    } else {
        (0.1 * hi.abs()).max(1e-3)
    };
    (lo - pad, hi + pad)
}

/// A time-series panel over `x` (s).
pub fn time_panel(area: &Area, p: &Panel, x: (f64, f64), bands: Bands) -> R<()> {
    let (y0, y1) = y_range(p);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 15))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(62)
        .build_cartesian_2d(x.0..x.1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(&p.y)
        .x_label_formatter(&|v| short(*v))
        .y_label_formatter(&|v| short(*v))
        .x_labels(12)
        .y_labels(8)
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .light_line_style(RGBColor(246, 246, 246))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(err)?;
    let grey = RGBColor(190, 190, 190).mix(0.35);
    chart
        .draw_series(
            bands
                .phases
                .iter()
                .map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], grey.filled())),
        )
        .map_err(err)?;
    let pink = RGBColor(255, 150, 150).mix(0.25);
    chart
        .draw_series(
            bands
                .dib
                .iter()
                .map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], pink.filled())),
        )
        .map_err(err)?;
    for &(a, b) in bands.dib {
        for t in [a, b] {
            chart
                .draw_series(DashedLineSeries::new(
                    [(t, y0), (t, y1)],
                    5,
                    4,
                    BLACK.mix(0.6).stroke_width(1),
                ))
                .map_err(err)?;
        }
    }
    let mut labelled = false;
    for l in &p.lines {
        // Non-finite samples would be drawn far off the axes: leave them out.
        let finite: Vec<(f64, f64)> = l.pts.iter().copied().filter(|p| p.1.is_finite()).collect();
        let pts = decimate(finite, 3000);
        // One pixel wide: plotters joins thicker polylines with miters, which overshoot far
        // past a spike's tip (a 2 ms tension peak would poke out of the axes).
        let style = l.color.stroke_width(1);
        let drawn = if l.dashed {
            chart
                .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                .map_err(err)?
        } else {
            chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(err)?
        };
        if !l.label.is_empty() {
            labelled = true;
            let c = l.color;
            drawn.label(l.label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
            });
        }
    }
    for (v, c, label) in &p.hlines {
        let c = *c;
        let drawn = chart
            .draw_series(DashedLineSeries::new(
                [(x.0, *v), (x.1, *v)],
                8,
                5,
                c.stroke_width(2),
            ))
            .map_err(err)?;
        if !label.is_empty() {
            labelled = true;
            drawn.label(label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
            });
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font((FONT, 12))
            .draw()
            .map_err(err)?;
    }
    if let Some(note) = &p.note {
        let (w, h) = area.dim_in_pixel();
        area.draw(&Text::new(
            note.clone(),
            ((w / 2) as i32 - 4 * note.len() as i32, (h / 2) as i32),
            (FONT, 15).into_font().color(&BLACK.mix(0.6)),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// One data set of a histogram panel (values in us).
pub struct HistSet<'a> {
    pub label: String,
    pub values: &'a [f64],
    pub color: RGBColor,
    pub filled: bool,
}

fn log_bins(lo: f64, hi: f64, per_decade: usize) -> Vec<f64> {
    let a = lo.log10().floor();
    let b = hi.log10().ceil().max(a + 1.0);
    let n = ((b - a) * per_decade as f64).round() as usize;
    (0..=n)
        .map(|k| 10f64.powf(a + k as f64 / per_decade as f64))
        .collect()
}

fn counts(values: &[f64], edges: &[f64]) -> Vec<u64> {
    let mut c = vec![0u64; edges.len() - 1];
    let a = edges[0].log10();
    let per = (edges.len() - 1) as f64 / (edges[edges.len() - 1].log10() - a);
    for &v in values {
        if v.is_finite() {
            let k = ((v.max(edges[0]).log10() - a) * per).floor() as usize;
            let last = c.len() - 1;
            c[k.min(last)] += 1;
        }
    }
    c
}

/// A linear-axis tick: the fewest decimals that show it (up to 4).
pub fn short(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// A log-axis tick: no trailing ".0" on whole numbers.
fn tick_label(v: f64) -> String {
    if v >= 1.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

/// Histograms on log-log axes; `vlines` mark percentiles (value us, colour, label).
pub fn hist_panel(
    area: &Area,
    title: &str,
    x_desc: &str,
    sets: &[HistSet],
    vlines: &[(f64, RGBColor, String)],
) -> R<()> {
    let all = sets.iter().flat_map(|s| s.values.iter().copied());
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in all.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        lo = 1.0;
        hi = 1000.0;
    }
    let edges = log_bins(lo.max(0.1), hi.max(lo * 10.0), 16);
    let hists: Vec<Vec<u64>> = sets.iter().map(|s| counts(s.values, &edges)).collect();
    let ymax = hists.iter().flatten().copied().max().unwrap_or(1).max(1) as f64;
    let (x0, x1) = (edges[0], edges[edges.len() - 1]);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 15))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(56)
        .build_cartesian_2d((x0..x1).log_scale(), (0.8..ymax * 2.0).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("cycles")
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(err)?;
    for (s, h) in sets.iter().zip(&hists) {
        let c = s.color;
        let series = if s.filled {
            chart
                .draw_series(h.iter().enumerate().filter(|(_, n)| **n > 0).map(|(k, n)| {
                    Rectangle::new(
                        [(edges[k], 0.8), (edges[k + 1], *n as f64)],
                        c.mix(0.55).filled(),
                    )
                }))
                .map_err(err)?
        } else {
            let mut pts = Vec::new();
            for (k, n) in h.iter().enumerate() {
                let y = (*n as f64).max(0.8);
                pts.extend([(edges[k], y), (edges[k + 1], y)]);
            }
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(err)?
        };
        series.label(s.label.as_str()).legend(move |(x, y)| {
            Rectangle::new([(x, y - 5), (x + 16, y + 5)], c.mix(0.7).filled())
        });
    }
    for (v, c, label) in vlines {
        if *v > 0.0 && v.is_finite() {
            let c = *c;
            chart
                .draw_series(DashedLineSeries::new(
                    [(v.clamp(x0, x1), 0.8), (v.clamp(x0, x1), ymax * 2.0)],
                    6,
                    4,
                    c.stroke_width(2),
                ))
                .map_err(err)?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font((FONT, 12))
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Draws into an RGB buffer and writes it as PNG.
pub fn save(
    path: &Path,
    size: (u32, u32),
    title: &str,
    draw: impl FnOnce(&Area) -> R<()>,
) -> R<()> {
    fonts()?;
    let mut buf = vec![255u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let body = root.titled(title, (FONT, 20)).map_err(err)?;
        draw(&body)?;
        root.present().map_err(err)?;
    }
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), size.0, size.1);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()
        .and_then(|mut w| w.write_image_data(&buf))
        .map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(short(10.0), "10");
        assert_eq!(short(0.0005), "0.0005");
        assert_eq!(short(-0.00001), "0");
        assert_eq!(short(2.5), "2.5");
        assert_eq!(tick_label(1000.0), "1000");
    }

    #[test]
    fn decimation_keeps_spikes_and_order() {
        let mut pts: Vec<(f64, f64)> = (0..100_000).map(|k| (k as f64 * 1e-3, 3.0)).collect();
        pts[54_321].1 = 46.0;
        pts[77_777].1 = -1.0;
        let d = decimate(pts, 2000);
        assert!(d.len() <= 2002);
        assert!(d.iter().any(|p| p.1 == 46.0) && d.iter().any(|p| p.1 == -1.0));
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    #[test]
    fn log_bins_count_every_value_once() {
        let edges = log_bins(3.0, 4000.0, 10);
        assert_eq!(edges[0], 1.0);
        assert!((edges[edges.len() - 1] - 10_000.0).abs() < 1e-6);
        let v = [3.0, 30.0, 31.0, 300.0, 3999.0, 0.5, 1e9];
        let c = counts(&v, &edges);
        assert_eq!(c.iter().sum::<u64>(), v.len() as u64);
        // 0.5 clamps into the first bin, 1e9 into the last.
        assert_eq!(c[0], 1);
        assert_eq!(c[c.len() - 1], 1);
    }
}
