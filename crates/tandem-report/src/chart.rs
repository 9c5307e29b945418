//! Grouped bar charts as SVG (plotters, SVG backend only): one bar per group and series
//! (the mean), ±1 sd whiskers, optional dots (e.g. one per participant), axis titles with
//! units, a linear or logarithmic y axis and a legend.

use crate::ReportError;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The y axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum YScale {
    /// From 0, linear.
    Linear,
    /// Logarithmic, ticks labelled `1e<k>` (for values spanning decades).
    Log,
}

/// One bar: the mean of a group and series, its standard deviation and its dots.
#[derive(Clone, Debug, PartialEq)]
pub struct Bar {
    /// Index into [`BarChart::groups`].
    pub group: usize,
    /// Index into [`BarChart::series`].
    pub series: usize,
    /// Height (`None`: "no data" is written instead).
    pub mean: Option<f64>,
    /// Whisker half-length (`None`: no whisker).
    pub sd: Option<f64>,
    /// Values drawn as dots over the bar, spread across its width.
    pub points: Vec<f64>,
}

/// A grouped bar chart.
#[derive(Clone, Debug, PartialEq)]
pub struct BarChart {
    /// Title.
    pub title: String,
    /// X axis title.
    pub x_label: String,
    /// Y axis title, with its unit.
    pub y_label: String,
    /// Y axis scale.
    pub scale: YScale,
    /// Group names along the x axis.
    pub groups: Vec<String>,
    /// Series names (legend entries; bars of a group are drawn side by side, one per series).
    pub series: Vec<String>,
    /// Bars.
    pub bars: Vec<Bar>,
    /// Legend entry of the dots (no entry when `None`).
    pub points_label: Option<String>,
    /// Width and height, pixels.
    pub size: (u32, u32),
}

const COLOURS: [RGBColor; 4] = [
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0x94, 0x67, 0xbd),
];
const FONT: &str = "sans-serif";
const GRID: RGBColor = RGBColor(0xdd, 0xdd, 0xdd);
const GREY: RGBColor = RGBColor(0x88, 0x88, 0x88);
/// Fraction of a group's slot covered by its bars.
const GROUP_WIDTH: f64 = 0.7;

impl BarChart {
    /// The chart as an SVG document.
    pub fn to_svg(&self) -> Result<String, ReportError> {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, self.size).into_drawing_area();
            root.fill(&WHITE)?;
            let x = -0.5..(self.groups.len().max(1) as f64 - 0.5);
            let (lo, hi) = self.y_range();
            let mut builder = ChartBuilder::on(&root);
            builder
                .caption(&self.title, (FONT, 18))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(64);
            match self.scale {
                YScale::Linear => {
                    let mut chart = builder.build_cartesian_2d(x, lo..hi)?;
                    self.draw(&mut chart, lo, lo + 0.03 * (hi - lo))?;
                }
                YScale::Log => {
                    let mut chart = builder.build_cartesian_2d(x, (lo..hi).log_scale())?;
                    self.draw(&mut chart, lo, lo * (hi / lo).powf(0.03))?;
                }
            }
            root.present()?;
        }
        Ok(svg)
    }

    /// The y range: from 0 (linear) or the decade below the smallest positive mean (log) to
    /// above the highest whisker or dot, with room for the legend.
    fn y_range(&self) -> (f64, f64) {
        let top = self
            .bars
            .iter()
            .flat_map(|b| {
                let whisker = b.mean.map(|m| m + b.sd.unwrap_or(0.0));
                whisker.into_iter().chain(b.points.iter().copied())
            })
            .fold(0.0f64, f64::max);
        match self.scale {
            YScale::Linear => (0.0, if top > 0.0 { top * 1.3 } else { 1.0 }),
            YScale::Log => {
                let top = top.max(1.0);
                let low = self
                    .bars
                    .iter()
                    .filter_map(|b| b.mean)
                    .filter(|m| *m > 0.0)
                    .fold(top, f64::min);
                let d_lo = low.log10().floor().min(0.0);
                let d_hi = top.log10().ceil().max(d_lo + 1.0);
                let room = 0.3 * (d_hi - d_lo);
                (10f64.powf(d_lo), 10f64.powf(d_hi + room))
            }
        }
    }

    fn group_name(&self, v: f64) -> String {
        let i = v.round();
        if (v - i).abs() > 1e-6 || i < 0.0 {
            return String::new();
        }
        self.groups.get(i as usize).cloned().unwrap_or_default()
    }

    fn tick(&self, v: f64) -> String {
        match self.scale {
            YScale::Log => {
                let d = v.log10().round();
                if (v.log10() - d).abs() < 1e-9 {
                    format!("1e{d}")
                } else {
                    String::new()
                }
            }
            YScale::Linear => {
                let s = format!("{v:.3}");
                let s = s.trim_end_matches('0').trim_end_matches('.');
                if s == "-0" { "0".into() } else { s.into() }
            }
        }
    }

    /// Left edge and width of a bar, in x axis units.
    fn slot(&self, b: &Bar) -> (f64, f64) {
        let w = GROUP_WIDTH / self.series.len().max(1) as f64;
        (b.group as f64 - GROUP_WIDTH / 2.0 + b.series as f64 * w, w)
    }

    fn draw<'a, DB, Y>(
        &self,
        chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>,
        base: f64,
        note_y: f64,
    ) -> Result<(), ReportError>
    where
        DB: DrawingBackend + 'a,
        Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        let x_fmt = |v: &f64| self.group_name(*v);
        let y_fmt = |v: &f64| self.tick(*v);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .bold_line_style(GRID)
            .light_line_style(WHITE)
            .x_labels(self.groups.len().max(1))
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()?;
        self.draw_bars(chart, base)?;
        self.draw_whiskers(chart, base)?;
        self.draw_points(chart)?;
        let no_data = self.bars.iter().filter(|b| b.mean.is_none()).map(|b| {
            let (x0, w) = self.slot(b);
            let style = (FONT, 14)
                .into_font()
                .color(&GREY)
                .pos(Pos::new(HPos::Center, VPos::Bottom));
            Text::new("no data", (x0 + w / 2.0, note_y), style)
        });
        chart.draw_series(no_data)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(GREY)
            .label_font((FONT, 14))
            .draw()?;
        Ok(())
    }

    fn draw_bars<'a, DB, Y>(
        &self,
        chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>,
        base: f64,
    ) -> Result<(), ReportError>
    where
        DB: DrawingBackend + 'a,
        Y: Ranged<ValueType = f64>,
    {
        for (s, name) in self.series.iter().enumerate() {
            let colour = COLOURS[s % COLOURS.len()];
            let rects = self.bars.iter().filter(|b| b.series == s).filter_map(|b| {
                let (x0, w) = self.slot(b);
                let top = b.mean?.max(base);
                Some(Rectangle::new(
                    [(x0 + 0.05 * w, base), (x0 + 0.95 * w, top)],
                    colour.filled(),
                ))
            });
            chart
                .draw_series(rects)?
                .label(name.clone())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 12, y + 6)], colour.filled())
                });
        }
        Ok(())
    }

    fn draw_whiskers<'a, DB, Y>(
        &self,
        chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>,
        base: f64,
    ) -> Result<(), ReportError>
    where
        DB: DrawingBackend + 'a,
        Y: Ranged<ValueType = f64>,
    {
        let whiskers = self.bars.iter().flat_map(|b| {
            let (x0, w) = self.slot(b);
            let (cx, cap) = (x0 + w / 2.0, w * 0.15);
            let ends = b.mean.zip(b.sd).map(|(m, sd)| ((m - sd).max(base), m + sd));
            ends.into_iter().flat_map(move |(lo, hi)| {
                [
                    vec![(cx, lo), (cx, hi)],
                    vec![(cx - cap, lo), (cx + cap, lo)],
                    vec![(cx - cap, hi), (cx + cap, hi)],
                ]
                .map(|p| PathElement::new(p, BLACK))
            })
        });
        chart.draw_series(whiskers)?;
        Ok(())
    }

    fn draw_points<'a, DB, Y>(
        &self,
        chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>,
    ) -> Result<(), ReportError>
    where
        DB: DrawingBackend + 'a,
        Y: Ranged<ValueType = f64>,
    {
        let dot = BLACK.mix(0.75).filled();
        let dots = self.bars.iter().flat_map(|b| {
            let (x0, w) = self.slot(b);
            let n = b.points.len().max(1) as f64;
            b.points.iter().enumerate().map(move |(i, v)| {
                let x = x0 + w * (0.1 + 0.8 * (i as f64 + 0.5) / n);
                Circle::new((x, *v), 3.5, dot)
            })
        });
        let anno = chart.draw_series(dots)?;
        if let Some(label) = &self.points_label {
            // The legend's dot is an octagon, so that `<circle>`s are the data's dots only.
            anno.label(label.clone()).legend(move |(x, y)| {
                let ring = (0..8).map(|k| {
                    let a = std::f64::consts::FRAC_PI_4 * f64::from(k);
                    (
                        x + 6 + (3.5 * a.cos()).round() as i32,
                        y + (3.5 * a.sin()).round() as i32,
                    )
                });
                Polygon::new(ring.collect::<Vec<_>>(), dot)
            });
        }
        Ok(())
    }
}

/// One participant of a [`PairedChart`]: a value per condition, joined by a line.
#[derive(Clone, Debug, PartialEq)]
pub struct Subject {
    /// Name (not drawn; for the reader of the data).
    pub name: String,
    /// Index into [`PairedChart::series`] (e.g. the participant's device).
    pub series: usize,
    /// One value per condition of [`PairedChart::conditions`] (`None`: no value, no dot).
    pub values: Vec<Option<f64>>,
}

/// The mean of a series in a condition, with its interval.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupMean {
    /// Index into [`PairedChart::series`].
    pub series: usize,
    /// Index into [`PairedChart::conditions`].
    pub condition: usize,
    /// Mean (`None`: nothing drawn).
    pub mean: Option<f64>,
    /// 95 % interval (`None`: no whisker).
    pub ci95: Option<(f64, f64)>,
}

/// The y axis of a [`PairedChart`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum YAxis {
    /// A bounded quantity (e.g. α in [0, 1]): the axis is exactly this range.
    Bounded(f64, f64),
    /// A non-negative quantity: from 0 to a little above the highest value.
    FromZero,
}

/// A paired-data chart: conditions along x, a dot per participant and condition with a line
/// joining each participant's dots, and per series (device) the mean over participants with
/// its 95 % interval beside the dots. Dots and their legend marker are the same circle; the
/// legend sits right of the plot, outside the data.
#[derive(Clone, Debug, PartialEq)]
pub struct PairedChart {
    /// Title.
    pub title: String,
    /// X axis title.
    pub x_label: String,
    /// Y axis title, with its unit.
    pub y_label: String,
    /// The y axis.
    pub y_axis: YAxis,
    /// Conditions along the x axis.
    pub conditions: Vec<String>,
    /// Series names (legend entries, e.g. `participant, device sim`).
    pub series: Vec<String>,
    /// Participants.
    pub subjects: Vec<Subject>,
    /// Means and intervals.
    pub means: Vec<GroupMean>,
    /// Legend entry of the means (`mean ± 95 % CI over participants`).
    pub mean_label: String,
    /// Width and height, pixels.
    pub size: (u32, u32),
}

/// Width of the legend column right of a paired chart, pixels.
const LEGEND_WIDTH: u32 = 190;
/// Radius of a participant's dot (and of its legend marker), pixels.
const DOT_RADIUS: i32 = 4;
/// Horizontal spread of the participants' dots around a condition, x axis units.
const SPREAD: f64 = 0.16;
/// Where the means are drawn, right of the condition, x axis units.
const MEAN_OFFSET: f64 = 0.3;

impl PairedChart {
    /// The chart as an SVG document.
    pub fn to_svg(&self) -> Result<String, ReportError> {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, self.size).into_drawing_area();
            root.fill(&WHITE)?;
            let root = root.titled(&self.title, (FONT, 18))?;
            let (plot, side) = root.split_horizontally(self.size.0.saturating_sub(LEGEND_WIDTH));
            let k = self.conditions.len().max(1) as f64;
            let (lo, hi) = self.y_range();
            let mut chart = ChartBuilder::on(&plot)
                .margin(12)
                .x_label_area_size(44)
                .y_label_area_size(64)
                .build_cartesian_2d(-0.5..(k - 0.5), lo..hi)?;
            let x_fmt = |v: &f64| self.condition_name(*v);
            let y_fmt = |v: &f64| tick_label(*v);
            chart
                .configure_mesh()
                .disable_x_mesh()
                .bold_line_style(GRID)
                .light_line_style(WHITE)
                .x_labels(self.conditions.len().max(1))
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 15))
                .draw()?;
            self.draw_subjects(&mut chart)?;
            self.draw_means(&mut chart)?;
            self.draw_no_data(&mut chart, lo + 0.03 * (hi - lo))?;
            self.draw_legend(&side)?;
            root.present()?;
        }
        Ok(svg)
    }

    /// The y range: the bounds of a bounded quantity; else from 0 to 8 % above the highest
    /// value or interval end (1 when everything is 0).
    fn y_range(&self) -> (f64, f64) {
        match self.y_axis {
            YAxis::Bounded(lo, hi) => (lo, hi),
            YAxis::FromZero => {
                let values = self.subjects.iter().flat_map(|s| s.values.iter().flatten());
                let ends = self.means.iter().filter_map(|m| m.ci95.map(|c| c.1));
                let top = values.copied().chain(ends).fold(0.0f64, f64::max);
                (0.0, if top > 0.0 { top * 1.08 } else { 1.0 })
            }
        }
    }

    fn condition_name(&self, v: f64) -> String {
        let i = v.round();
        if (v - i).abs() > 1e-6 || i < 0.0 {
            return String::new();
        }
        self.conditions.get(i as usize).cloned().unwrap_or_default()
    }

    /// The x of participant `j` of `m` at condition `c`: spread around the condition.
    fn subject_x(c: usize, j: usize, m: usize) -> f64 {
        let f = if m > 1 {
            j as f64 / (m - 1) as f64 - 0.5
        } else {
            0.0
        };
        c as f64 - 0.05 + SPREAD * f
    }

    fn draw_subjects<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    ) -> Result<(), ReportError> {
        let m = self.subjects.len();
        let line = GREY.mix(0.6).stroke_width(1);
        for (j, s) in self.subjects.iter().enumerate() {
            let points: Vec<(f64, f64)> = s
                .values
                .iter()
                .enumerate()
                .filter_map(|(c, v)| v.map(|v| (Self::subject_x(c, j, m), v)))
                .collect();
            // Lines join consecutive conditions the participant has values in.
            chart.draw_series(std::iter::once(PathElement::new(points.clone(), line)))?;
            let colour = COLOURS[s.series % COLOURS.len()];
            chart.draw_series(
                points
                    .into_iter()
                    .map(|p| Circle::new(p, DOT_RADIUS, colour.mix(0.85).filled())),
            )?;
        }
        Ok(())
    }

    fn draw_means<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    ) -> Result<(), ReportError> {
        let n_series = self.series.len().max(1);
        for g in &self.means {
            let Some(mean) = g.mean else { continue };
            let x = g.condition as f64 + MEAN_OFFSET + 0.07 * g.series as f64;
            let colour = if n_series == 1 {
                BLACK
            } else {
                COLOURS[g.series % COLOURS.len()]
            };
            let mut parts = vec![PathElement::new(
                vec![(x - 0.05, mean), (x + 0.05, mean)],
                colour.stroke_width(3),
            )];
            if let Some((lo, hi)) = g.ci95 {
                let style = colour.stroke_width(1);
                parts.push(PathElement::new(vec![(x, lo), (x, hi)], style));
                for y in [lo, hi] {
                    parts.push(PathElement::new(
                        vec![(x - 0.025, y), (x + 0.025, y)],
                        style,
                    ));
                }
            }
            chart.draw_series(parts)?;
        }
        Ok(())
    }

    /// "no data" over the conditions where no participant has a value.
    fn draw_no_data<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
        y: f64,
    ) -> Result<(), ReportError> {
        let empty = (0..self.conditions.len()).filter(|c| {
            self.subjects
                .iter()
                .all(|s| s.values.get(*c).copied().flatten().is_none())
        });
        let style = (FONT, 14)
            .into_font()
            .color(&GREY)
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        chart.draw_series(empty.map(|c| Text::new("no data", (c as f64, y), style.clone())))?;
        Ok(())
    }

    fn draw_legend<DB: DrawingBackend>(
        &self,
        side: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), ReportError> {
        let font = (FONT, 14)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        let mut y = 40;
        for (i, name) in self.series.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            side.draw(&Circle::new((14, y), DOT_RADIUS, colour.mix(0.85).filled()))?;
            side.draw(&Text::new(name.clone(), (28, y), font.clone()))?;
            y += 22;
        }
        let colour = if self.series.len() > 1 { GREY } else { BLACK };
        side.draw(&PathElement::new(
            vec![(8, y), (20, y)],
            colour.stroke_width(3),
        ))?;
        side.draw(&PathElement::new(vec![(14, y - 7), (14, y + 7)], colour))?;
        side.draw(&Text::new(self.mean_label.clone(), (28, y), font.clone()))?;
        y += 22;
        side.draw(&PathElement::new(
            vec![(6, y), (22, y)],
            GREY.mix(0.6).stroke_width(1),
        ))?;
        side.draw(&Text::new("same participant", (28, y), font))?;
        Ok(())
    }
}

/// A linear axis tick: up to 3 decimals, trailing zeros trimmed.
fn tick_label(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}
