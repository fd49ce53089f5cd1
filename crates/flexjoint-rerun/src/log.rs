//! Logging a run with the Rerun SDK (the `rerun` feature).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rerun::{
    Arrows3D, Boxes3D, Capsules3D, Color, Cylinders3D, Ellipsoids3D, Mesh3D, Points3D,
    RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines, TimeColumn, Transform3D,
    ViewCoordinates,
};

use crate::scene::{Pose, RunData, Shape};
use crate::{Error, RecordingStats, Sink};

/// The timeline of every per-sample entity.
pub(crate) const TIMELINE: &str = "sim_time";

/// Length of the force arrow per newton, m/N.
pub(crate) const FORCE_ARROW_M_PER_N: f64 = 0.01;

/// Length of the joint-axis arrows, m.
const AXIS_ARROW_M: f32 = 0.08;

/// The three poses of the robot: entity name, trace column prefix, colour
/// override (RGBA) of the ghosts.
const POSES: [(&str, &str, Option<[u8; 4]>); 3] = [
    ("true", "q", None),
    ("reference", "q_d", Some([60, 200, 90, 70])),
    ("estimate", "q_hat", Some([70, 120, 255, 70])),
];

/// The per-joint plots: trace quantity and plot entity.
const PLOTS: [&str; 6] = ["q", "q_d", "q_hat", "deflection", "tau", "sigma_hat"];

fn sdk(e: impl std::fmt::Display) -> Error {
    Error::Sdk(e.to_string())
}

#[allow(clippy::cast_possible_truncation)]
fn f3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

#[allow(clippy::cast_possible_truncation)]
fn quat(r: &Matrix3<f64>) -> rerun::Quaternion {
    let q = UnitQuaternion::from_matrix(r);
    rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32])
}

#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
fn color(c: [f32; 4]) -> Color {
    let b = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    Color::from_unmultiplied_rgba(b(c[0]), b(c[1]), b(c[2]), b(c[3]))
}

fn transform(p: &Pose) -> Transform3D {
    Transform3D::from_translation_rotation(f3(&p.translation), quat(&p.rotation))
}

/// Every data chunk of the recording at `path` (the rrd decoder).
pub(crate) fn read_chunks(path: &std::path::Path) -> Result<Vec<rerun::log::Chunk>, Error> {
    let shown = path.display();
    let file =
        std::fs::File::open(path).map_err(|e| Error::Input(format!("cannot read {shown}: {e}")))?;
    let mut out = Vec::new();
    for msg in re_log_encoding::DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.map_err(|e| Error::Input(format!("{shown}: not a Rerun recording: {e}")))?;
        if let rerun::log::LogMsg::ArrowMsg(_, m) = msg {
            out.push(
                rerun::log::Chunk::from_arrow_msg(&m)
                    .map_err(|e| Error::Input(format!("{shown}: bad chunk: {e}")))?,
            );
        }
    }
    Ok(out)
}

pub(crate) fn write(data: &RunData, sink: &Sink) -> Result<RecordingStats, Error> {
    let builder = RecordingStreamBuilder::new("flexjoint");
    let rec = match sink {
        Sink::File(path) => builder.save(path).map_err(|e| Error::Write {
            path: path.clone(),
            message: e.to_string(),
        })?,
        Sink::Spawn => {
            if crate::find_viewer().is_none() {
                return Err(Error::ViewerMissing);
            }
            builder.spawn().map_err(sdk)?
        }
    };
    let stats = log_all(&rec, data)?;
    rec.flush_blocking().map_err(|e| match sink {
        Sink::File(path) => Error::Write {
            path: path.clone(),
            message: e.to_string(),
        },
        Sink::Spawn => sdk(e),
    })?;
    Ok(stats)
}

fn log_all(rec: &RecordingStream, data: &RunData) -> Result<RecordingStats, Error> {
    rec.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP())
        .map_err(sdk)?;
    let n = data.trace.len();
    let time = || TimeColumn::new_duration_secs(TIMELINE, data.trace.t.iter().copied());
    let links = &data.scene.links;

    // the robot: visuals once (static, in the link frame), poses per sample
    for (set, prefix, ghost) in POSES {
        if data.joint_lookup(prefix, 0).is_none() {
            continue;
        }
        for (i, link) in links.iter().enumerate() {
            let base = format!("world/robot/{set}/{}", link.name);
            for (k, v) in link.visuals.iter().enumerate() {
                let path = format!("{base}/visual_{k}");
                rec.log_static(path.as_str(), &transform(&v.origin))
                    .map_err(sdk)?;
                let c = ghost.map_or_else(
                    || color(v.color.unwrap_or([0.7, 0.7, 0.72, 1.0])),
                    |g| Color::from_unmultiplied_rgba(g[0], g[1], g[2], g[3]),
                );
                log_shape(rec, &path, &v.shape, c)?;
            }
            if set == "true" {
                if let crate::scene::JointMotion::Revolute(a)
                | crate::scene::JointMotion::Prismatic(a) = link.motion
                {
                    rec.log_static(
                        format!("{base}/joint_axis").as_str(),
                        &Arrows3D::from_vectors([f3(&(a * f64::from(AXIS_ARROW_M)))])
                            .with_colors([Color::from_rgb(230, 180, 30)])
                            .with_labels([link.joint.clone().unwrap_or_default()]),
                    )
                    .map_err(sdk)?;
                }
            }
            let _ = i;
        }
        // poses of all links, sample by sample
        let mut per_link: Vec<(Vec<[f32; 3]>, Vec<rerun::Quaternion>)> =
            vec![(Vec::with_capacity(n), Vec::with_capacity(n)); links.len()];
        for k in 0..n {
            let Some(q) = data.joint_lookup(prefix, k) else {
                break;
            };
            let poses = data.scene.poses(&|j| q.get(j).copied());
            for (p, (tr, rot)) in poses.iter().zip(per_link.iter_mut()) {
                tr.push(f3(&p.translation));
                rot.push(quat(&p.rotation));
            }
        }
        for (link, (tr, rot)) in links.iter().zip(per_link) {
            let columns = Transform3D::update_fields()
                .with_many_translation(tr)
                .with_many_quaternion(rot)
                .columns_of_unit_batches()
                .map_err(sdk)?;
            rec.send_columns(
                format!("world/robot/{set}/{}", link.name).as_str(),
                [time()],
                columns,
            )
            .map_err(sdk)?;
        }
    }

    log_environment(rec, data)?;

    // scalar plots
    let joints: Vec<&str> = data.robot.model.joint_names().collect();
    for quantity in PLOTS {
        for j in &joints {
            if let Some(c) = data.trace.column(&format!("{quantity}.{j}")) {
                send_scalars(rec, &format!("plots/{quantity}/{j}"), &data.trace.t, c)?;
            }
        }
    }
    for (column, entity) in [
        ("contact_force", "plots/contact/force"),
        ("contact_depth", "plots/contact/depth"),
        ("port_clearance", "plots/contact/port_clearance"),
        ("port_force", "plots/contact/port_force"),
    ] {
        if let Some(c) = data.trace.column(column) {
            send_scalars(rec, entity, &data.trace.t, c)?;
        }
    }
    Ok(RecordingStats {
        samples: n,
        links: links.len(),
    })
}

/// One scalar series; non-finite values (a port clearance of `inf`: no
/// collider near the port) are left out.
fn send_scalars(rec: &RecordingStream, entity: &str, t: &[f64], v: &[f64]) -> Result<(), Error> {
    let (t, v): (Vec<f64>, Vec<f64>) = t
        .iter()
        .zip(v)
        .filter(|(_, v)| v.is_finite())
        .map(|(t, v)| (*t, *v))
        .unzip();
    let name = entity.trim_start_matches("plots/").replace('/', ".");
    rec.log_static(entity, &SeriesLines::new().with_names([name]))
        .map_err(sdk)?;
    rec.send_columns(
        entity,
        [TimeColumn::new_duration_secs(TIMELINE, t)],
        Scalars::new(v).columns_of_unit_batches().map_err(sdk)?,
    )
    .map_err(sdk)
}

#[allow(clippy::cast_possible_truncation)]
fn log_shape(rec: &RecordingStream, path: &str, shape: &Shape, c: Color) -> Result<(), Error> {
    let r = match shape {
        Shape::Box(s) => rec.log_static(
            path,
            &Boxes3D::from_sizes([[s[0] as f32, s[1] as f32, s[2] as f32]])
                .with_colors([c])
                .with_fill_mode(rerun::FillMode::Solid),
        ),
        Shape::Cylinder { radius, length } => rec.log_static(
            path,
            &Cylinders3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                .with_colors([c])
                .with_fill_mode(rerun::FillMode::Solid),
        ),
        Shape::Capsule { radius, length } => rec.log_static(
            path,
            // Rerun's capsule runs from the origin along +z; the URDF's is centred
            &Capsules3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                .with_translations([[0.0, 0.0, -(*length as f32) / 2.0]])
                .with_colors([c])
                .with_fill_mode(rerun::FillMode::Solid),
        ),
        Shape::Sphere(radius) => rec.log_static(
            path,
            &Ellipsoids3D::from_radii([*radius as f32])
                .with_colors([c])
                .with_fill_mode(rerun::FillMode::Solid),
        ),
        Shape::Mesh {
            vertices,
            triangles,
        } => rec.log_static(
            path,
            &Mesh3D::new(vertices.iter().copied())
                .with_triangle_indices(triangles.iter().copied())
                .with_albedo_factor(c.0),
        ),
    };
    r.map_err(sdk)
}

/// A unit vector's rotation from +z.
fn z_onto(n: &Vector3<f64>) -> Matrix3<f64> {
    let q = UnitQuaternion::rotation_between(&Vector3::z(), n).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    *q.to_rotation_matrix().matrix()
}

/// The port ring (a tube between `inner_radius` and `inner_radius + wall`,
/// `thickness` long), the tissue box, and per sample the contact point and
/// the force arrow.
fn log_environment(rec: &RecordingStream, data: &RunData) -> Result<(), Error> {
    let Some(env) = &data.scenario.environment else {
        return Ok(());
    };
    if let Some(p) = &env.port {
        let axis = Vector3::from(p.axis).normalize();
        let centre = Vector3::from(p.position) + Vector3::from(p.misalignment);
        let r = z_onto(&axis);
        let (vertices, triangles) =
            ring_mesh(p.inner_radius, p.inner_radius + p.wall, p.thickness, 48);
        rec.log_static(
            "world/environment/port",
            &transform(&Pose {
                rotation: r,
                translation: centre,
            }),
        )
        .map_err(sdk)?;
        rec.log_static(
            "world/environment/port",
            &Mesh3D::new(vertices)
                .with_triangle_indices(triangles)
                .with_albedo_factor(Color::from_unmultiplied_rgba(200, 200, 210, 255).0),
        )
        .map_err(sdk)?;
    }
    if let Some(t) = &env.tissue {
        let normal = Vector3::from(t.normal).normalize();
        let surface = Vector3::from(t.surface);
        #[allow(clippy::cast_possible_truncation)]
        let (hw, hd) = (t.half_width as f32, (t.depth / 2.0) as f32);
        rec.log_static(
            "world/environment/tissue",
            &transform(&Pose {
                rotation: z_onto(&normal),
                translation: surface - normal * (t.depth / 2.0),
            }),
        )
        .map_err(sdk)?;
        rec.log_static(
            "world/environment/tissue",
            &Boxes3D::from_half_sizes([[hw, hw, hd]])
                .with_colors([Color::from_unmultiplied_rgba(230, 140, 140, 90)])
                .with_fill_mode(rerun::FillMode::Solid),
        )
        .map_err(sdk)?;
        let force = data.trace.column("contact_force");
        if let Some(force) = force {
            let model = &data.robot.model;
            let body_links: Vec<Option<usize>> = model
                .bodies()
                .iter()
                .map(|b| data.scene.link_index(&b.link))
                .collect();
            let mut points = Vec::new();
            let mut vectors = Vec::new();
            let mut counts = Vec::with_capacity(data.trace.len());
            for (k, f) in force.iter().enumerate() {
                let contact = data.joint_lookup("q", k).and_then(|q| {
                    let poses = data.scene.poses(&|j| q.get(j).copied());
                    let body_poses: Vec<Pose> = body_links
                        .iter()
                        .map(|i| i.map_or(Pose::IDENTITY, |i| poses[i]))
                        .collect();
                    crate::scene::tissue_contact_point(
                        &data.colliders,
                        &body_poses,
                        &surface,
                        &normal,
                    )
                });
                match contact {
                    Some(p) if *f > 0.0 => {
                        points.push(f3(&p));
                        // the instrument's force on the tissue (into it), so that the arrow
                        // is not hidden inside the instrument
                        vectors.push(f3(&(-normal * (*f * FORCE_ARROW_M_PER_N))));
                        counts.push(1);
                    }
                    _ => counts.push(0),
                }
            }
            let time = || TimeColumn::new_duration_secs(TIMELINE, data.trace.t.iter().copied());
            rec.log_static(
                "world/environment/contact/force",
                &Arrows3D::update_fields()
                    .with_colors([Color::from_rgb(230, 30, 30)])
                    .with_radii([0.0015]),
            )
            .map_err(sdk)?;
            rec.send_columns(
                "world/environment/contact/point",
                [time()],
                Points3D::update_fields()
                    .with_positions(points.clone())
                    .columns(counts.clone())
                    .map_err(sdk)?,
            )
            .map_err(sdk)?;
            rec.send_columns(
                "world/environment/contact/force",
                [time()],
                Arrows3D::update_fields()
                    .with_vectors(vectors)
                    .with_origins(points)
                    .columns(counts)
                    .map_err(sdk)?,
            )
            .map_err(sdk)?;
        }
    }
    Ok(())
}

/// Triangles of a tube along z (centred): inner and outer walls and the two
/// annular faces, `segments` around.
#[allow(clippy::cast_possible_truncation, clippy::cast_precision_loss)]
fn ring_mesh(inner: f64, outer: f64, length: f64, segments: u32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let mut v = Vec::new();
    let h = (length / 2.0) as f32;
    for s in 0..segments {
        let a = f64::from(s) / f64::from(segments) * std::f64::consts::TAU;
        let (sin, cos) = a.sin_cos();
        for r in [inner, outer] {
            for z in [-h, h] {
                v.push([(r * cos) as f32, (r * sin) as f32, z]);
            }
        }
    }
    // vertex 4 s + (2 radius + height)
    let id = |s: u32, outer: u32, top: u32| 4 * (s % segments) + 2 * outer + top;
    let mut t = Vec::new();
    for s in 0..segments {
        let quads = [
            // inner wall, outer wall, bottom, top
            (id(s, 0, 0), id(s + 1, 0, 0), id(s + 1, 0, 1), id(s, 0, 1)),
            (id(s, 1, 0), id(s, 1, 1), id(s + 1, 1, 1), id(s + 1, 1, 0)),
            (id(s, 0, 0), id(s, 1, 0), id(s + 1, 1, 0), id(s + 1, 0, 0)),
            (id(s, 0, 1), id(s + 1, 0, 1), id(s + 1, 1, 1), id(s, 1, 1)),
        ];
        for (a, b, c, d) in quads {
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    (v, t)
}
