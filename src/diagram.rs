//! Footfall (stance/swing) diagrams of a gait, the chart roboticists read and the paper's Figure 16
//! shows: legs as rows, moves as columns, stance filled. As terminal text and as SVG.

use crate::body::{BodyPlan, Side};
use crate::gait::Gait;
use crate::model::Model;
use plotters::prelude::*;

/// Grounded-leg masks for the first `moves` moves of a gait as the model walks it.
pub fn stance_columns(
    model: &Model,
    gait: &Gait,
    moves: u32,
    neighbour_inhibitors: u16,
) -> Vec<u16> {
    model
        .trace_sections(gait.start(), gait.iterative(), moves, neighbour_inhibitors)
        .iter()
        .map(|m| m.stance)
        .collect()
}

/// A sensible width: the start section and two full cycles, at most 96 moves.
pub fn default_moves(gait: &Gait) -> u32 {
    ((gait.start().len() + 2 * gait.iterative().len()).clamp(8, 96)) as u32
}

fn leg_label(leg: usize) -> String {
    let side = match BodyPlan::side(leg) {
        Side::Right => 'R',
        Side::Left => 'L',
    };
    format!("leg {leg} {side}{}", BodyPlan::segment(leg) + 1)
}

/// Rows ordered as the body is seen from above: left legs, then right legs, front to back.
fn display_order(plan: BodyPlan) -> Vec<usize> {
    let left = (0..plan.legs()).filter(|l| l % 2 == 1);
    let right = (0..plan.legs()).filter(|l| l % 2 == 0);
    left.chain(right).collect()
}

/// Whether move `index` (0-based) is the first of a pass of the iterative section.
fn pass_begins(gait: &Gait, index: usize) -> bool {
    index
        .checked_sub(gait.start().len())
        .is_some_and(|into_cycle| into_cycle.is_multiple_of(gait.iterative().len()))
}

/// The terminal chart: `█` stance (foot on the ground), `·` swing; `|` marks where each pass of
/// the iterative section begins.
pub fn to_terminal(model: &Model, gait: &Gait, moves: u32, neighbour_inhibitors: u16) -> String {
    let columns = stance_columns(model, gait, moves, neighbour_inhibitors);
    let plan = gait.plan();
    let mut text = String::new();
    let mut ruler = String::from("          ");
    for index in 0..columns.len() {
        if pass_begins(gait, index) {
            ruler.push('|');
        }
        let move_number = index + 1;
        ruler.push(if move_number % 10 == 0 {
            char::from_digit((move_number / 10 % 10) as u32, 10).unwrap_or('0')
        } else {
            ' '
        });
    }
    text.push_str(ruler.trim_end());
    text.push('\n');
    for leg in display_order(plan) {
        let mut row = format!("{:<10}", leg_label(leg));
        for (index, stance) in columns.iter().enumerate() {
            if pass_begins(gait, index) {
                row.push('|');
            }
            row.push(if stance >> leg & 1 == 1 { '█' } else { '·' });
        }
        text.push_str(&row);
        text.push('\n');
    }
    text
}

/// The SVG chart: one row per leg, a filled bar for every move the foot is on the ground, dashed
/// lines where each pass of the iterative section begins.
pub fn to_svg(
    model: &Model,
    gait: &Gait,
    moves: u32,
    neighbour_inhibitors: u16,
    title: &str,
) -> String {
    let columns = stance_columns(model, gait, moves, neighbour_inhibitors);
    let plan = gait.plan();
    let order = display_order(plan);
    let mut svg = String::new();
    {
        let width = (120 + 14 * columns.len()).max(360) as u32;
        let height = (90 + 30 * order.len()) as u32;
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE)
            .expect("drawing into a string cannot fail");
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(80)
            .build_cartesian_2d(0f64..columns.len() as f64, 0f64..order.len() as f64)
            .expect("valid chart ranges");
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("move")
            .x_labels(columns.len().min(20))
            .y_labels(0)
            .draw()
            .expect("drawing into a string cannot fail");
        let stance_colour = RGBColor(40, 40, 40);
        for (row, &leg) in order.iter().enumerate() {
            let y = (order.len() - row - 1) as f64;
            let (x_px, y_px) = chart.backend_coord(&(0.0, y + 0.5));
            root.draw(&Text::new(
                leg_label(leg),
                (x_px - 70, y_px - 6),
                ("sans-serif", 12).into_font(),
            ))
            .expect("drawing into a string cannot fail");
            let bars = columns
                .iter()
                .enumerate()
                .filter(|(_, s)| *s >> leg & 1 == 1)
                .map(|(x, _)| {
                    Rectangle::new(
                        [(x as f64, y + 0.15), (x as f64 + 1.0, y + 0.85)],
                        stance_colour.filled(),
                    )
                });
            chart
                .draw_series(bars)
                .expect("drawing into a string cannot fail");
        }
        let boundaries = (0..columns.len())
            .filter(|&i| pass_begins(gait, i))
            .map(|i| {
                PathElement::new(
                    vec![(i as f64, 0.0), (i as f64, order.len() as f64)],
                    RED.stroke_width(1),
                )
            });
        chart
            .draw_series(boundaries)
            .expect("drawing into a string cannot fail");
        root.present().expect("drawing into a string cannot fail");
    }
    svg
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capabilities::Capabilities;
    use crate::gait::reference;

    #[test]
    fn tripod_chart_alternates_the_two_tripods() {
        let model = Model::paper(&Capabilities::defaults(BodyPlan::Six)).unwrap();
        let chart = to_terminal(&model, &reference::tripod(), 8, 0);
        let rows: Vec<&str> = chart.lines().collect();
        assert_eq!(rows.len(), 7);
        // Leg 1 (left front) pushes first; leg 3 (left middle) is in the other tripod.
        assert!(rows[1].starts_with("leg 1 L1  |██··|██··"), "{chart}");
        assert!(rows[2].starts_with("leg 3 L2  |··██|··██"), "{chart}");
        let svg = to_svg(&model, &reference::tripod(), 8, 0, "tripod");
        assert!(svg.starts_with("<svg") && svg.contains("leg 5 L3"));
        // The background, then one bar per grounded leg-move: three legs down in each of 8 moves.
        assert_eq!(svg.matches("<rect").count(), 1 + 3 * 8);
    }
}
