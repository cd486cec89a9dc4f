//! Log–log line plots (error against time) as SVG and PNG, with plotters.
//!
//! SVG text is left to the viewer's fonts. The PNG is drawn by plotters'
//! bitmap backend, whose text would need a system font library (font-kit)
//! or a font file; instead [`GlyphBackend`] draws text with the
//! pre-rasterised Noto Sans Mono glyphs of the `noto-sans-mono-bitmap`
//! crate, so a fresh machine with only Rust builds and draws it.

use crate::MeasureError;
use noto_sans_mono_bitmap::{FontWeight, RasterHeight, get_raster, get_raster_width};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
    text_anchor::{HPos, VPos},
};
use sl_render::RenderError;
use sl_render::output::write_atomically;
use std::path::Path;

/// One curve: a label and its (x, y) points, both > 0.
#[derive(Clone, Debug)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Points in drawing order.
    pub points: Vec<(f64, f64)>,
}

/// A log–log plot of curves.
#[derive(Clone, Debug)]
pub struct LogLogPlot {
    /// Caption above the plot.
    pub title: String,
    /// Horizontal axis description.
    pub x_label: String,
    /// Vertical axis description.
    pub y_label: String,
    /// The curves, one colour each.
    pub curves: Vec<Curve>,
}

const SIZE: (u32, u32) = (800, 560);
const GLYPH: RasterHeight = RasterHeight::Size16;

/// Wraps plotters' bitmap backend and draws text with bitmap glyphs.
struct GlyphBackend<'a>(BitMapBackend<'a>);

impl DrawingBackend for GlyphBackend<'_> {
    type ErrorType = <BitMapBackend<'static> as DrawingBackend>::ErrorType;
    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.present()
    }
    fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_pixel(p, c)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_line(a, b, s)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_rect(a, b, s, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        v: I,
        s: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.fill_polygon(v, s)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        c: BackendCoord,
        r: u32,
        s: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_circle(c, r, s, fill)
    }
    fn estimate_text_size<T: BackendTextStyle>(
        &self,
        text: &str,
        _: &T,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let w = get_raster_width(FontWeight::Regular, GLYPH) * text.chars().count();
        Ok((w as u32, GLYPH.val() as u32))
    }
    fn draw_text<T: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &T,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let (tw, th) = self.estimate_text_size(text, style)?;
        let (tw, th) = (tw as i32, th as i32);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -tw,
            HPos::Center => -tw / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -th / 2,
            VPos::Bottom => -th,
        };
        let colour = style.color();
        let trans = style.transform();
        let cw = get_raster_width(FontWeight::Regular, GLYPH) as i32;
        let (w, h) = self.get_size();
        for (i, ch) in text.chars().enumerate() {
            let Some(glyph) =
                get_raster(ch, FontWeight::Regular, GLYPH).or_else(|| get_raster('?', FontWeight::Regular, GLYPH))
            else {
                continue;
            };
            for (y, row) in glyph.rows().enumerate() {
                for (x, &v) in row.iter().enumerate() {
                    if v == 0 {
                        continue;
                    }
                    let (x, y) = trans.transform(i as i32 * cw + x as i32 + dx, y as i32 + dy);
                    let (x, y) = (pos.0 + x, pos.1 + y);
                    if x >= 0 && y >= 0 && x < w as i32 && y < h as i32 {
                        let c = BackendColor {
                            alpha: colour.alpha * v as f64 / 255.0,
                            rgb: colour.rgb,
                        };
                        self.0.draw_pixel((x, y), c)?;
                    }
                }
            }
        }
        Ok(())
    }
}

/// A log-axis tick label at mantissas 1, 2 and 5 only (others stay
/// unlabelled, so labels never overlap); `exp` writes `2e-3`, else `0.002`.
fn tick_label(v: f64, exp: bool) -> String {
    if !(v > 0.0 && v.is_finite()) {
        return String::new();
    }
    let m = v / 10f64.powf(v.log10().floor());
    if ![1.0, 2.0, 5.0].iter().any(|t| (m - t).abs() < 0.01 * t) {
        return String::new();
    }
    if exp {
        format!("{v:.0e}")
    } else {
        let r = (v * 1e6).round() / 1e6;
        format!("{r}")
    }
}

/// The range of `values` widened to whole powers of ten where close.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in values.filter(|v| *v > 0.0 && v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return 0.1..1.0;
    }
    if hi <= lo * 1.0001 {
        hi = lo * 2.0;
    }
    (lo / 1.3)..(hi * 1.3)
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, plot: &LogLogPlot) -> Result<(), MeasureError>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| MeasureError::Plot { message: e.to_string() };
    root.fill(&WHITE).map_err(e)?;
    let points = || plot.curves.iter().flat_map(|c| c.points.iter());
    let xs = log_range(points().map(|p| p.0));
    let ys = log_range(points().map(|p| p.1));
    let mut chart = ChartBuilder::on(&root)
        .caption(&plot.title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(80)
        .build_cartesian_2d(xs.log_scale(), ys.log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(&plot.x_label)
        .y_desc(&plot.y_label)
        .x_label_formatter(&|v| tick_label(*v, false))
        .y_label_formatter(&|v| tick_label(*v, true))
        .draw()
        .map_err(e)?;
    for (i, c) in plot.curves.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                c.points.iter().copied(),
                Color::stroke_width(&colour, 2),
            ))
            .map_err(e)?
            .label(&c.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], Color::stroke_width(&colour, 2)));
        chart
            .draw_series(c.points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        // plotters sizes the box by its own font estimate; at 20 px it is
        // wide enough for both the SVG text and the PNG's glyphs.
        .label_font(("sans-serif", 20))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

/// Writes the plot as SVG to `svg` and as PNG to `png` (either optional).
pub fn write_plot(plot: &LogLogPlot, svg: Option<&Path>, png: Option<&Path>) -> Result<(), MeasureError> {
    if let Some(path) = svg {
        let mut text = String::new();
        draw(SVGBackend::with_string(&mut text, SIZE).into_drawing_area(), plot)?;
        write_atomically(path, |tmp| {
            std::fs::write(tmp, &text).map_err(|e| RenderError::io(path, "cannot write", e))
        })?;
    }
    if let Some(path) = png {
        let mut buf = vec![255u8; (SIZE.0 * SIZE.1 * 3) as usize];
        draw(
            GlyphBackend(BitMapBackend::with_buffer(&mut buf, SIZE)).into_drawing_area(),
            plot,
        )?;
        let img = image::RgbImage::from_raw(SIZE.0, SIZE.1, buf).ok_or_else(|| MeasureError::Plot {
            message: "plot buffer of the wrong size".into(),
        })?;
        write_atomically(path, |tmp| {
            img.save_with_format(tmp, image::ImageFormat::Png)
                .map_err(|e| RenderError::file(path, format!("cannot write the PNG: {e}")))
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_label_one_two_five() {
        assert_eq!(tick_label(0.5, false), "0.5");
        assert_eq!(tick_label(20.0, false), "20");
        assert_eq!(tick_label(3.0, false), "");
        assert_eq!(tick_label(0.002, true), "2e-3");
    }

    #[test]
    fn writes_svg_and_png() {
        let dir = std::env::temp_dir().join(format!("sl-plot-test-{}", std::process::id()));
        let plot = LogLogPlot {
            title: "error against time".into(),
            x_label: "seconds".into(),
            y_label: "relMSE".into(),
            curves: vec![Curve {
                label: "path".into(),
                points: vec![(0.1, 1.0), (0.2, 0.5), (0.4, 0.25)],
            }],
        };
        let (svg, png) = (dir.join("p.svg"), dir.join("p.png"));
        write_plot(&plot, Some(&svg), Some(&png)).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg") && text.contains("relMSE") && text.contains("path"));
        let img = image::open(&png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), SIZE);
        // Text and curves drew something besides the white background.
        assert!(img.pixels().filter(|p| p.0 != [255, 255, 255]).count() > 1000);
    }
}
