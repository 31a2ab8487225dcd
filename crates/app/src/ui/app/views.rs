//! The window's views: the camera image with both tracking areas' reference pixels (one
//! colour per group, as in the paper's Fig. 1), the motion and the match's quality; the
//! absolute search's registered image beside the frame it searched, with the four
//! quadrants' minima and the verdict; the top-down map; and the live plots.

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, Vec2};
use egui_plot::{Legend, Line, Plot, PlotPoints, Points, Polygon};
use groundtrack_registry::{PATCH_SIDE, Source, Taken, Verdict};
use groundtrack_vehicle::Frame;

use super::{Seen, Series, WorldView};
use groundtrack_localize::to_world;

/// The groups' colours: the paper's Fig. 1 draws one red, one blue.
const GROUP_COLOURS: [Color32; 2] = [
    Color32::from_rgb(255, 60, 60),
    Color32::from_rgb(70, 140, 255),
];

/// The motion arrow's length per pixel of motion a frame.
const ARROW_PER_PX: f32 = 12.0;

/// The textures the views keep from one drawing to the next.
#[derive(Default)]
pub struct Textures {
    camera: Option<egui::TextureHandle>,
    registered: Option<egui::TextureHandle>,
    searched: Option<egui::TextureHandle>,
    /// The sequence numbers they show, so they are uploaded once.
    camera_seq: Option<u64>,
    searched_seq: Option<u64>,
}

fn gray_image(frame: &Frame) -> egui::ColorImage {
    let (w, h, stride) = (
        frame.width as usize,
        frame.height as usize,
        frame.stride as usize,
    );
    let mut pixels = Vec::with_capacity(w * h);
    for row in frame.data.chunks(stride.max(1)).take(h) {
        pixels.extend(row.iter().take(w).map(|&v| Color32::from_gray(v)));
    }
    pixels.resize(w * h, Color32::BLACK);
    egui::ColorImage::new([w, h], pixels)
}

fn upload(
    ctx: &egui::Context,
    slot: &mut Option<egui::TextureHandle>,
    name: &str,
    image: egui::ColorImage,
) -> egui::TextureId {
    match slot {
        Some(handle) => {
            handle.set(image, egui::TextureOptions::NEAREST);
            handle.id()
        }
        None => {
            let handle = ctx.load_texture(name, image, egui::TextureOptions::NEAREST);
            let id = handle.id();
            *slot = Some(handle);
            id
        }
    }
}

/// A painter over `width` × (aspect) of the ui, and the rect the image fills.
fn image_area(ui: &mut egui::Ui, w: u32, h: u32, width: f32) -> (egui::Painter, Rect) {
    let height = width * h as f32 / w.max(1) as f32;
    let (response, painter) = ui.allocate_painter(Vec2::new(width, height), Sense::hover());
    (painter, response.rect)
}

/// The camera image, reference pixels, motion, quality.
pub fn camera(ui: &mut egui::Ui, ctx: &egui::Context, t: &mut Textures, seen: &Seen) {
    ui.heading("Camera");
    let Some(s) = &seen.latest else {
        ui.label("no frame yet");
        return;
    };
    let f = &s.frame;
    if f.width == 0 {
        return;
    }
    if t.camera_seq != Some(f.seq) || t.camera.is_none() {
        upload(ctx, &mut t.camera, "camera", gray_image(f));
        t.camera_seq = Some(f.seq);
    }
    let Some(texture) = &t.camera else { return };
    let width = ui.available_width().min(520.0);
    let (painter, rect) = image_area(ui, f.width, f.height, width);
    let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
    painter.image(texture.id(), rect, uv, Color32::WHITE);
    let scale = rect.width() / f.width as f32;
    let at = |x: f32, y: f32| rect.min + Vec2::new(x, y) * scale;
    for (points, colour) in s.reference.iter().zip(GROUP_COLOURS) {
        let mut area = Rect::NOTHING;
        for &(x, y) in points {
            let p = at(x, y);
            area.extend_with(p);
            painter.circle_filled(p, 1.6, colour);
        }
        if area.is_positive() {
            painter.rect_stroke(
                area.expand(3.0),
                0.0,
                Stroke::new(1.0, colour),
                egui::StrokeKind::Outside,
            );
        }
    }
    if let Some((dx, dy)) = seen.motion_px() {
        // The image moves opposite to the vehicle: the arrow shows the floor's motion.
        let v = Vec2::new(dx as f32, dy as f32) * ARROW_PER_PX;
        painter.arrow(rect.center(), v, Stroke::new(2.5, Color32::YELLOW));
    }
    let r = &s.record;
    ui.label(format!(
        "frame {}   quality {:.2}   SAD {:.1} DN/px   relative search {:.2} ms{}",
        r.seq,
        r.quality,
        r.sad_per_px,
        r.relative_ms,
        if r.lost { "   LOST" } else { "" }
    ));
}

/// The absolute search: the registered image, the frame searched, the quadrants.
pub fn search(ui: &mut egui::Ui, ctx: &egui::Context, t: &mut Textures, seen: &Seen) {
    ui.separator();
    ui.heading("Absolute search");
    let Some(view) = seen.latest.as_ref().and_then(|s| s.search.as_ref()) else {
        ui.label("none yet (searches run while repeating)");
        return;
    };
    let rec = &view.record;
    if t.searched_seq != Some(rec.searched_seq) || t.searched.is_none() {
        let side = PATCH_SIDE;
        let patch = egui::ColorImage::from_gray([side, side], &view.registered);
        upload(ctx, &mut t.registered, "registered", patch);
        upload(ctx, &mut t.searched, "searched", gray_image(&view.searched));
        t.searched_seq = Some(rec.searched_seq);
    }
    let (Some(registered), Some(searched)) = (&t.registered, &t.searched) else {
        return;
    };
    let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
    let f = &view.searched;
    ui.horizontal(|ui| {
        ui.vertical(|ui| {
            ui.label(match rec.source {
                Source::Taught => format!("registered image {}", rec.image_index),
                Source::Experience { session } => format!(
                    "registered image {}, as repeat {session} found it",
                    rec.image_index
                ),
            });
            let (painter, rect) = image_area(ui, 1, 1, 132.0);
            painter.image(registered.id(), rect, uv, Color32::WHITE);
        });
        ui.vertical(|ui| {
            ui.label(format!("found in frame {}", rec.searched_seq));
            let (painter, rect) = image_area(ui, f.width, f.height, 300.0);
            painter.image(searched.id(), rect, uv, Color32::WHITE);
            let registered = &view.registered_pose;
            let found = (view.result.as_ref()).and_then(|r| r.offset.map(|o| (r.verdict, o)));
            if let Some((verdict, offset)) = found {
                // Where the search found the registered image: its pixel o (from the
                // centre) at c + R(θr − θ')·o + R(−θ')·(tr − test − T), θ' = θest + Δθ
                // (the search's model, registry::search).
                let scale = rect.width() / f.width.max(1) as f32;
                let heading = rec.before.theta_rad + offset.theta_rad;
                let (ts, tc) = (registered.theta_rad - heading).sin_cos();
                let (hs, hc) = (-heading).sin_cos();
                let dx = registered.x_px - rec.before.x_px - offset.t_px.x;
                let dy = registered.y_px - rec.before.y_px - offset.t_px.y;
                let centre = (
                    f64::from(f.width) / 2.0 + hc * dx - hs * dy,
                    f64::from(f.height) / 2.0 + hs * dx + hc * dy,
                );
                let half = PATCH_SIDE as f64; // 44 half-resolution pixels a side
                let corner = |ox: f64, oy: f64| {
                    let x = centre.0 + tc * ox - ts * oy;
                    let y = centre.1 + ts * ox + tc * oy;
                    rect.min + Vec2::new(x as f32, y as f32) * scale
                };
                let corners = vec![
                    corner(-half, -half),
                    corner(half, -half),
                    corner(half, half),
                    corner(-half, half),
                ];
                let colour = verdict_colour(Some(verdict));
                painter.add(egui::Shape::closed_line(corners, Stroke::new(2.0, colour)));
            }
        });
    });
    let name = |q: usize| QUADRANT_NAMES.get(q).copied().unwrap_or("other");
    let verdict = match rec.found.map(|f| (f.verdict, f.taken)) {
        Some((Verdict::Accepted, Taken::Four)) => "accepted".into(),
        Some((Verdict::Accepted, Taken::Three { left_out })) => format!(
            "accepted from three quadrants, the {} left out",
            name(left_out)
        ),
        Some((Verdict::Accepted, Taken::Two { kept: [a, b] })) => {
            format!(
                "accepted from two quadrants, the {} and the {}",
                name(a),
                name(b)
            )
        }
        Some((verdict, _)) => rejection(verdict).into(),
        None => "could not run".into(),
    };
    ui.colored_label(verdict_colour(rec.found.map(|f| f.verdict)), verdict);
    if let Some(result) = &view.result {
        egui::Grid::new("quadrants").striped(true).show(ui, |ui| {
            ui.strong("quadrant");
            ui.strong("own minimum (i, j, k)");
            ui.strong("at the whole's rotation");
            ui.strong("SAD");
            ui.end_row();
            let quadrants = QUADRANT_NAMES.iter().zip(&result.quadrants);
            for ((name, q), p) in quadrants.zip(&result.placed) {
                ui.label(*name);
                ui.label(format!("{:+}, {:+}, {:+}", q.i, q.j, q.k));
                ui.label(format!("{:+}, {:+}", p.i, p.j));
                ui.label(p.sad.to_string());
                ui.end_row();
            }
        });
    }
    let before = to_world(&rec.before, 1.0);
    let after = to_world(&rec.after, 1.0);
    ui.label(format!(
        "correction {:+.2}, {:+.2} px, {:+.3}°{}   search {:.1} ms",
        after.x_m * 1000.0 - before.x_m * 1000.0,
        after.y_m * 1000.0 - before.y_m * 1000.0,
        (after.theta_rad - before.theta_rad).to_degrees(),
        if rec.applied {
            " (applied)"
        } else {
            " (not applied)"
        },
        rec.ms
    ));
}

/// The quadrants' names, in the search's order.
const QUADRANT_NAMES: [&str; 4] = ["top left", "top right", "bottom left", "bottom right"];

/// Why a search that ran was not accepted.
fn rejection(verdict: Verdict) -> &'static str {
    match verdict {
        Verdict::Accepted => "accepted",
        Verdict::Disagree => "rejected: the quadrants disagree",
        Verdict::OutOfRange => "rejected: the minimum is at the edge of the range",
        Verdict::NoTexture => "rejected: the registered image shows no texture",
    }
}

fn verdict_colour(verdict: Option<Verdict>) -> Color32 {
    match verdict {
        Some(Verdict::Accepted) => Color32::from_rgb(40, 200, 80),
        _ => Color32::from_rgb(230, 120, 30),
    }
}

fn line<'a>(name: &str, series: &Series) -> Line<'a> {
    Line::new(name.to_owned(), PlotPoints::from(series.0.clone()))
}

fn circle(centre: [f64; 2], radius: f64) -> Vec<[f64; 2]> {
    (0..24)
        .map(|k| {
            let a = f64::from(k) / 24.0 * std::f64::consts::TAU;
            [centre[0] + radius * a.cos(), centre[1] + radius * a.sin()]
        })
        .collect()
}

/// The top-down map: way points and registered images, the estimate, the truth, the
/// poles, the vehicle; drag to pan, scroll to zoom, double-click to fit.
pub fn map(ui: &mut egui::Ui, seen: &Seen, world: Option<&WorldView>) {
    ui.heading("Map");
    let mm_per_px = seen.mm_per_px();
    let path: Vec<[f64; 2]> = seen
        .path
        .iter()
        .map(|p| {
            let w = to_world(p, mm_per_px);
            seen.map_point(w.x_m, w.y_m)
        })
        .collect();
    let vehicle = seen.latest.as_ref().map(|s| {
        let (x, y, heading) = match s.record.truth {
            Some(t) => (t.vehicle.x_m, t.vehicle.y_m, t.vehicle.theta_rad),
            None => {
                let w = to_world(&s.record.estimate, mm_per_px);
                let [x, y] = seen.map_point(w.x_m, w.y_m);
                (x, y, seen.map_heading(w.theta_rad))
            }
        };
        let [length, width] = world.map_or([0.5, 0.39], |w| w.body_m);
        let (sin, cos) = heading.sin_cos();
        [(0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.5, -0.5)]
            .iter()
            .map(|&(a, b)| {
                let (dx, dy) = (a * length, b * width);
                [x + cos * dx - sin * dy, y + sin * dx + cos * dy]
            })
            .collect::<Vec<_>>()
    });
    Plot::new("map")
        .data_aspect(1.0)
        .legend(Legend::default())
        .x_axis_label("x, m")
        .y_axis_label("y, m")
        .show(ui, |plot| {
            if let Some(world) = world {
                let brown = Color32::from_rgb(200, 110, 50);
                for &pole in &world.poles {
                    plot.polygon(
                        Polygon::new("poles", circle(pole, world.pole_radius_m)).fill_color(brown),
                    );
                }
                // A 1 cm pole is a speck on a room's map: marked as well.
                let poles = PlotPoints::from(world.poles.clone());
                plot.points(Points::new("poles", poles).radius(3.5).color(brown));
            }
            plot.points(
                Points::new("registered images", PlotPoints::from(path))
                    .radius(2.0)
                    .color(Color32::from_rgb(120, 200, 120)),
            );
            plot.line(line("truth", &seen.truth).color(Color32::from_rgb(230, 230, 230)));
            plot.line(line("estimate", &seen.estimate).color(Color32::from_rgb(255, 180, 40)));
            if let Some(outline) = vehicle {
                plot.polygon(
                    Polygon::new("vehicle", outline)
                        .fill_color(Color32::from_rgba_unmultiplied(70, 140, 255, 60)),
                );
            }
        });
}

/// The live plots: deviation, the steering commands and heading deviation along the leg,
/// the searches' times, frame-in → command-out.
pub fn plots(ui: &mut egui::Ui, seen: &Seen) {
    let height = (ui.available_height() / 5.0 - 24.0).max(64.0);
    let plot = |ui: &mut egui::Ui, id: &str, x: &str, y: &str, lines: Vec<Line>| {
        ui.label(format!("{y} against {x}"));
        Plot::new(id.to_owned())
            .height(height)
            .legend(Legend::default())
            .show(ui, |p| {
                for l in lines {
                    p.line(l);
                }
            });
    };
    plot(
        ui,
        "deviation",
        "m driven in the leg",
        "deviation, mm",
        vec![line("L, mm", &seen.deviation)],
    );
    plot(
        ui,
        "steering",
        "m driven in the leg",
        "steering, servo units",
        vec![
            line("front", &seen.steering[0]),
            line("rear", &seen.steering[1]),
        ],
    );
    plot(
        ui,
        "heading",
        "m driven in the leg",
        "heading deviation, °",
        vec![line("dA, °", &seen.heading)],
    );
    plot(
        ui,
        "search",
        "s",
        "search times, ms",
        vec![
            line("relative", &seen.relative_ms),
            line("absolute", &seen.absolute_ms),
        ],
    );
    plot(
        ui,
        "latency",
        "s",
        "frame-in -> command-out, ms",
        vec![line("latency", &seen.latency_ms)],
    );
}
