//! Normal maps end to end (issue 17): a normal-mapped plane under a
//! grazing light renders like the same bumps built as geometry, block by
//! block (a wrong tangent frame breaks it), and photon mapping agrees with
//! the path tracer on a room with a strongly normal-mapped floor.

use crate::photon::check_photon_methods_agree_with_the_path_tracer;
use crate::*;
use glam::Vec4;
use sl_geometry::generate_tangents;
use sl_scene::{Filter, NormalTexture, Texture, TextureInfo, Wrap};

/// Ridges across x: height `A sin(2π x / λ)`, slope at most 2πA/λ = 0.25
/// (14°), so a light 30° above the horizon casts no shadows on them.
const AMPLITUDE: f32 = 0.02;
const WAVELENGTH: f32 = 0.5;
/// Strips (flat facets) over x ∈ [−1, 1]; one normal-map texel each.
const STRIPS: usize = 256;

fn strip_x(i: usize) -> f32 {
    -1.0 + 2.0 * i as f32 / STRIPS as f32
}

fn height(x: f32) -> f32 {
    AMPLITUDE * (std::f32::consts::TAU * x / WAVELENGTH).sin()
}

/// The slope of strip `i`'s facet (its chord).
fn strip_slope(i: usize) -> f32 {
    (height(strip_x(i + 1)) - height(strip_x(i))) / (strip_x(i + 1) - strip_x(i))
}

/// The ridges as geometry: flat strips over z ∈ [−1, 1], facing +y.
fn ridges() -> TriangleMesh {
    let mut positions = Vec::new();
    for i in 0..=STRIPS {
        let x = strip_x(i);
        positions.push(Vec3::new(x, height(x), -1.0));
        positions.push(Vec3::new(x, height(x), 1.0));
    }
    let mut indices = Vec::new();
    for i in 0..STRIPS as u32 {
        let (a0, b0, a1, b1) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
        indices.push([a0, b1, a1]);
        indices.push([a0, b0, b1]);
    }
    let n = indices.len();
    TriangleMesh::from_triangles(positions, indices, vec![0; n])
}

/// The flat floor `floor(1, 0)` with texture coordinates `uv(x, z)` of
/// the corners and MikkTSpace tangents, each passed through `frame` (the
/// identity, or a deliberately wrong frame).
fn mapped_floor(uv: UvMap, frame: FrameEdit) -> TriangleMesh {
    let mut m = floor(1.0, 0);
    m.normals = vec![Vec3::Y; 4];
    m.texcoords = m.positions.iter().map(|p| uv(p.x, p.z)).collect();
    let tangents = generate_tangents(&m.positions, &m.normals, &m.texcoords, &m.indices).expect("tangents");
    m.tangents = tangents.into_iter().map(frame).collect();
    m
}

/// Strip `i`'s facet normal in the tangent frame (tangent, bitangent,
/// normal) whose tangent and bitangent have `x_axis` as their x
/// components: `(1, 0)` for u along x, `(0, −1)` for v along x (glTF's
/// bitangent, the map's +y, points towards −v), encoded as a texel.
fn strip_texel(i: usize, x_axis: Vec2) -> Vec3 {
    let s = strip_slope(i);
    let n = Vec3::new(-s * x_axis.x, -s * x_axis.y, 1.0).normalize();
    (n + Vec3::ONE) * 0.5
}

/// The scene of `mesh` with material `material`, lit by the sun 30°
/// above the horizon from +x, seen from 4 m straight above.
fn sunlit(mesh: TriangleMesh, material: Material, textures: Vec<Texture>) -> Scene {
    let elevation = 30f32.to_radians();
    SceneBuilder {
        mesh,
        materials: vec![material],
        textures,
        lights: vec![Light::Directional {
            direction: Vec3::new(-elevation.cos(), -elevation.sin(), 0.0),
            irradiance: Vec3::splat(3.0),
        }],
        camera: Some(Camera::look_at(Vec3::new(0.0, 4.0, 0.0), Vec3::ZERO, Vec3::NEG_Z, 0.45)),
        ..Default::default()
    }
    .build(1.0)
}

/// Texture coordinates of the floor at `(x, z)`.
type UvMap = fn(f32, f32) -> Vec2;
/// A change made to every tangent (the identity, or a wrong frame).
type FrameEdit = fn(Vec4) -> Vec4;

/// The normal-mapped floor with texture coordinates `uv`, its texture
/// holding the strips across u (`along_u`) or across v.
fn normal_mapped(uv: UvMap, along_u: bool, frame: FrameEdit) -> Scene {
    let (x_axis, w, h) = if along_u {
        (Vec2::X, STRIPS, 1)
    } else {
        (Vec2::NEG_Y, 1, STRIPS)
    };
    let texels = (0..STRIPS).map(|i| strip_texel(i, x_axis)).collect();
    let texture = Texture::new(w, h, texels)
        .with_wrap(Wrap::ClampToEdge, Wrap::ClampToEdge)
        .with_filter(Filter::Nearest);
    let mut material = Material::lambertian("mapped", Vec3::splat(0.8));
    material.normal_texture = Some(NormalTexture {
        info: TextureInfo::new(0),
        scale: 1.0,
    });
    sunlit(mapped_floor(uv, frame), material, vec![texture])
}

/// Relative differences of two images: of the means, and the largest of
/// their 8×8 block means.
fn compare(a: &Film, b: &Film, width: u32) -> (f64, f64) {
    let block = |f: &Film, bx: u32, by: u32| {
        let mut s = 0.0;
        for y in by * 8..by * 8 + 8 {
            for x in bx * 8..bx * 8 + 8 {
                let p = f.pixels[(y * width + x) as usize];
                s += (p.x + p.y + p.z) as f64;
            }
        }
        s
    };
    let mut worst: f64 = 0.0;
    for by in 0..width / 8 {
        for bx in 0..width / 8 {
            let (x, y) = (block(a, bx, by), block(b, bx, by));
            worst = worst.max((x - y).abs() / y);
        }
    }
    ((mean(a) - mean(b)).abs() / mean(b), worst)
}

/// The same ridges as geometry and as a normal map on a flat floor, path
/// traced (direct light only: the flat floor cannot light itself, as the
/// strips slightly do) at 64×64, agree in the image mean within 0.5 % and
/// in every 8×8 block within 2 % — for MikkTSpace tangents along u, where
/// the ridges sit in the map's x (tangent) channel, and along v, where
/// they sit in its y (bitangent) channel. A wrong tangent frame (the
/// tangent turned around, or the bitangent's sign) mirrors the ridges'
/// shading, and blocks then differ by more than 15 %.
#[test]
fn normal_mapped_plane_matches_the_same_bumps_as_geometry_under_a_grazing_light() {
    let (w, spp) = (64, 8);
    let render = |scene: &Scene| path_trace(scene, w, w, spp, 11, 1);
    let geometry = render(&sunlit(
        ridges(),
        Material::lambertian("ridges", Vec3::splat(0.8)),
        Vec::new(),
    ));
    let u_along_x: UvMap = |x, z| Vec2::new((x + 1.0) / 2.0, (z + 1.0) / 2.0);
    let v_along_x: UvMap = |x, z| Vec2::new((z + 1.0) / 2.0, (x + 1.0) / 2.0);
    let right: FrameEdit = |t| t;
    let cases: [(&str, UvMap, bool, FrameEdit); 2] = [
        ("u along x, tangent turned", u_along_x, true, |t| {
            (-t.truncate()).extend(t.w)
        }),
        ("v along x, bitangent sign flipped", v_along_x, false, |t| {
            t.truncate().extend(-t.w)
        }),
    ];
    for (name, uv, along_u, wrong) in cases {
        let mapped = render(&normal_mapped(uv, along_u, right));
        let (mean_diff, block_diff) = compare(&mapped, &geometry, w);
        println!(
            "{name}: mean {:.5} vs geometry {:.5}: {:.3} % apart, worst 8×8 block {:.3} %",
            mean(&mapped),
            mean(&geometry),
            100.0 * mean_diff,
            100.0 * block_diff
        );
        assert!(
            mean_diff < 0.005,
            "{name}: image means {:.3} % apart",
            100.0 * mean_diff
        );
        assert!(
            block_diff < 0.02,
            "{name}: an 8×8 block {:.3} % apart",
            100.0 * block_diff
        );
        let (_, wrong_diff) = compare(&render(&normal_mapped(uv, along_u, wrong)), &geometry, w);
        println!("{name}: the wrong frame's worst block {:.2} %", 100.0 * wrong_diff);
        assert!(
            wrong_diff > 0.15,
            "{name}: the wrong frame is not told apart ({wrong_diff})"
        );
    }
}

/// A closed room (walls 0.6) whose floor is normal-mapped with a 4×4
/// checker of normals tilted 35° (towards ±u and ±v in turn), lit by a
/// point light under the ceiling.
fn normal_mapped_room(w: u32, h: u32) -> Scene {
    let mut mesh = box_inward(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0), 0);
    let mut floor = mapped_floor(|x, z| Vec2::new((x + 1.0) / 2.0, (z + 1.0) / 2.0), |t| t);
    for p in &mut floor.positions {
        p.y = 0.01;
    }
    floor.material_ids = vec![1; 2];
    mesh.append(&floor);
    let tilt = 35f32.to_radians();
    let texels = (0..16)
        .map(|k| {
            let sign = if (k / 4 + k % 4) % 2 == 0 { 1.0 } else { -1.0 };
            let n = if k % 2 == 0 {
                Vec3::new(sign * tilt.sin(), 0.0, tilt.cos())
            } else {
                Vec3::new(0.0, sign * tilt.sin(), tilt.cos())
            };
            (n + Vec3::ONE) * 0.5
        })
        .collect();
    let mut mapped = Material::lambertian("mapped floor", Vec3::splat(0.7));
    mapped.normal_texture = Some(NormalTexture {
        info: TextureInfo::new(0),
        scale: 1.0,
    });
    SceneBuilder {
        mesh,
        materials: vec![Material::lambertian("wall", Vec3::splat(0.6)), mapped],
        textures: vec![Texture::new(4, 4, texels).with_filter(Filter::Nearest)],
        lights: vec![Light::Point {
            position: Vec3::new(0.3, 1.8, 0.2),
            intensity: Vec3::splat(3.0),
        }],
        camera: Some(Camera::look_at(
            Vec3::new(0.0, 1.2, 0.95),
            Vec3::new(0.0, 0.3, -0.6),
            Vec3::Y,
            1.4,
        )),
        ..Default::default()
    }
    .build(w as f32 / h as f32)
}

/// Photons stored under a normal map carry the shading-normal cosine
/// ratio and bounce with the adjoint BSDF: photon mapping, split and
/// unsplit, agrees with the path tracer within 2 % of the image mean.
#[test]
fn photon_methods_agree_with_the_path_tracer_on_a_normal_mapped_floor() {
    check_photon_methods_agree_with_the_path_tracer("normal-mapped room", 256, normal_mapped_room);
}
