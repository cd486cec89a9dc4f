//! Materials: a glTF metallic-roughness material mapped to our BSDFs
//! (with a note where it is approximated), and the material of each
//! drawn primitive resolved on first use.

use super::Importer;
use crate::alpha::{Alpha, AlphaMode};
use crate::material::{Material, MaterialKind};
use crate::microfacet::ALPHA_MIN;
use glam::Vec3;

fn material_name(m: &gltf::Material) -> String {
    match (m.index(), m.name()) {
        (None, _) => "default".to_owned(),
        (Some(i), None) => format!("material {i}"),
        (Some(_), Some(n)) => n.to_owned(),
    }
}

/// " (material i)" for a material of the file, "" for glTF's default.
fn material_place(m: &gltf::Material) -> String {
    m.index().map(|i| format!(" (material {i})")).unwrap_or_default()
}

impl Importer<'_> {
    /// Our index of a primitive's material; the first use decodes its
    /// textures and reports its approximation.
    pub(super) fn material_index(&mut self, m: gltf::Material) -> Result<u32, String> {
        let i = match m.index() {
            Some(i) => i,
            None => match self.default_material {
                Some(i) => i as usize,
                None => {
                    let i = self.builder.materials.len();
                    self.builder.materials.push(convert_material(&m)?);
                    self.used.push(false);
                    self.default_material = Some(i as u32);
                    i
                }
            },
        };
        if !self.used[i] {
            self.used[i] = true;
            self.resolve_textures(i, &m)?;
            let material = &self.builder.materials[i];
            if let Some(note) = &material.approximation {
                self.builder
                    .notes
                    .push(format!("material \"{}\": {note}", material.name));
            }
        }
        Ok(i as u32)
    }
}

/// A glTF material in DESIGN.md's conventions. The base-colour texture is
/// resolved later, on first use ([`Importer::resolve_texture`]).
pub(super) fn convert_material(m: &gltf::Material) -> Result<Material, String> {
    let name = material_name(m);
    let pbr = m.pbr_metallic_roughness();
    let bc = pbr.base_color_factor();
    let metallic = pbr.metallic_factor();
    let roughness = pbr.roughness_factor();
    let emissive_factor = m.emissive_factor();
    let strength = m.emissive_strength().unwrap_or(1.0);
    let transmission = m.transmission().map_or(0.0, |t| t.transmission_factor());
    let ior_ext = m.ior();
    let ior = ior_ext.unwrap_or(1.5);
    check_factors(
        m,
        &name,
        bc,
        emissive_factor,
        [metallic, roughness, strength, transmission, ior],
    )?;
    let specular = specular_factors(m, &name)?;
    let attenuation = volume_attenuation(m, &name)?;
    let emission = Vec3::from(emissive_factor) * strength;
    let mut base_color = Vec3::new(bc[0], bc[1], bc[2]);
    let mut notes: Vec<String> = Vec::new();
    // KHR_materials_volume: thicknessFactor 0 (its default) is thin-walled.
    let thin = m.volume().is_none_or(|v| v.thickness_factor() == 0.0);
    let mut kind = bsdf_kind(
        [metallic, roughness, transmission, ior],
        thin,
        specular,
        &mut base_color,
        &mut notes,
    );
    if pbr.metallic_roughness_texture().is_some() && !transmits([metallic, transmission], thin) {
        // The texture varies metallic and roughness per hit, where
        // `Material::bsdf_textured` applies the rule above to the textured
        // values: the factors alone must not pick the Lambertian or mirror.
        let (specular, specular_color) = specular.unwrap_or((1.0, Vec3::ONE));
        kind = MaterialKind::MetallicRoughness {
            metallic,
            roughness,
            ior,
            specular,
            specular_color,
        };
    }
    let transmissive = matches!(
        kind,
        MaterialKind::Dielectric { .. } | MaterialKind::ThinDielectric { .. } | MaterialKind::RoughDielectric { .. }
    );
    if transmission > 0.0 && metallic > 0.0 && !transmissive {
        notes.push(format!(
            "transmission {transmission} is masked by metallic {metallic} (metals are opaque)"
        ));
    }
    let ior_ignored = match kind {
        MaterialKind::Lambertian => true,
        MaterialKind::Mirror => ior != 0.0,
        MaterialKind::MetallicRoughness { metallic, .. } => metallic == 1.0,
        MaterialKind::Dielectric { .. }
        | MaterialKind::ThinDielectric { .. }
        | MaterialKind::RoughDielectric { .. } => false,
    };
    if let Some(x) = ior_ext
        && ior_ignored
    {
        notes.push(format!(
            "KHR_materials_ior {x} has no effect on this BSDF (it has no dielectric layer)"
        ));
    }
    if specular.is_some() && !matches!(kind, MaterialKind::MetallicRoughness { .. }) {
        notes.push(format!(
            "KHR_materials_specular has no effect on this BSDF ({})",
            kind.name()
        ));
    }
    let solid = matches!(
        kind,
        MaterialKind::Dielectric { .. } | MaterialKind::RoughDielectric { .. }
    );
    if attenuation != Vec3::ZERO && !solid {
        notes.push(format!(
            "KHR_materials_volume attenuation has no effect on this BSDF ({}: no medium inside)",
            kind.name()
        ));
    }
    ignored_features(m, &mut notes);
    let alpha = material_alpha(m, &name, bc[3])?;
    Ok(Material {
        name,
        kind,
        base_color,
        base_color_texture: None,
        metallic_roughness_texture: None,
        normal_texture: None,
        emission,
        emissive_texture: None,
        alpha,
        attenuation: if solid { attenuation } else { Vec3::ZERO },
        approximation: (!notes.is_empty()).then(|| notes.join("; ")),
    })
}

/// `KHR_materials_specular`'s `(specularFactor, specularColorFactor)`,
/// checked (finite; the factor in [0, 1], the colour ≥ 0), if present.
fn specular_factors(m: &gltf::Material, name: &str) -> Result<Option<(f32, Vec3)>, String> {
    let Some(sp) = m.specular() else {
        return Ok(None);
    };
    let (factor, color) = (sp.specular_factor(), Vec3::from(sp.specular_color_factor()));
    if !(0.0..=1.0).contains(&factor) || !color.is_finite() || color.min_element() < 0.0 {
        return Err(format!(
            "material \"{name}\"{} has KHR_materials_specular specularFactor {factor} (must be in [0, 1]) and \
             specularColorFactor {color} (must be finite and ≥ 0). Fix the material.",
            material_place(m)
        ));
    }
    Ok(Some((factor, color)))
}

/// `KHR_materials_volume`'s Beer–Lambert coefficient
/// `σ = −ln(attenuationColor) / attenuationDistance` per metre (zero
/// without the extension or with an infinite distance, its default),
/// after checking `attenuationDistance` > 0, `thicknessFactor` ≥ 0 and
/// the colour in [0, 1], as the extension's schema demands.
/// `thicknessFactor` itself is a rasteriser's hint: a ray tracer measures
/// the path length inside the geometry.
fn volume_attenuation(m: &gltf::Material, name: &str) -> Result<Vec3, String> {
    let Some(v) = m.volume() else {
        return Ok(Vec3::ZERO);
    };
    let (distance, thickness) = (v.attenuation_distance(), v.thickness_factor());
    let color = Vec3::from(v.attenuation_color());
    let distance_ok = distance > 0.0;
    let thickness_ok = thickness.is_finite() && thickness >= 0.0;
    let color_ok = color.is_finite() && color.min_element() >= 0.0 && color.max_element() <= 1.0;
    if !distance_ok || !thickness_ok || !color_ok {
        return Err(format!(
            "material \"{name}\"{} has KHR_materials_volume attenuationDistance {distance} (must be > 0; omit it \
             for a clear medium), thicknessFactor {thickness} (must be finite and ≥ 0) and attenuationColor \
             {color} (each component in [0, 1]). Fix the material.",
            material_place(m)
        ));
    }
    if distance.is_infinite() {
        return Ok(Vec3::ZERO);
    }
    // −ln(0) = ∞: a black channel absorbs everything at any depth.
    Ok(Vec3::new(-color.x.ln(), -color.y.ln(), -color.z.ln()) / distance)
}

/// Every factor finite and in its range: baseColorFactor, emissiveFactor
/// and `[metallic, roughness, emissive strength, transmission, ior]`.
fn check_factors(
    m: &gltf::Material,
    name: &str,
    bc: [f32; 4],
    emissive_factor: [f32; 3],
    [metallic, roughness, strength, transmission, ior]: [f32; 5],
) -> Result<(), String> {
    let fail = |what: &str| {
        Err(format!(
            "material \"{name}\"{} has {what}. Fix the material.",
            material_place(m)
        ))
    };
    let factors = [
        ("baseColorFactor", &bc[..]),
        ("metallicFactor", &[metallic][..]),
        ("roughnessFactor", &[roughness][..]),
        ("emissiveFactor", &emissive_factor[..]),
        ("KHR_materials_emissive_strength", &[strength][..]),
        ("KHR_materials_transmission", &[transmission][..]),
        ("KHR_materials_ior", &[ior][..]),
    ];
    for (field, values) in factors {
        if values.iter().any(|v| !v.is_finite()) {
            return fail(&format!(
                "a non-finite {field} (NaN or Inf, e.g. a number too large for f32)"
            ));
        }
    }
    for (field, values) in &factors[..4] {
        if values.iter().any(|v| !(0.0..=1.0).contains(v)) {
            return fail(&format!("a {field} outside [0, 1] ({values:?})"));
        }
    }
    if !(0.0..=1.0).contains(&transmission) {
        return fail(&format!(
            "a KHR_materials_transmission factor {transmission} outside [0, 1]"
        ));
    }
    if strength < 0.0 {
        return fail(&format!("a negative KHR_materials_emissive_strength {strength}"));
    }
    if !(ior >= 1.0 || ior == 0.0) {
        return fail(&format!("KHR_materials_ior {ior}; it must be ≥ 1 (or exactly 0)"));
    }
    Ok(())
}

/// Whether `[metallic, transmission]` make a transmissive BSDF: any
/// transmission on a thin wall whose metallic factor is below ½ (a
/// mostly-metal surface is opaque: glTF's metal absorbs what it does not
/// reflect), and a transmission of the dielectric part, `transmission ·
/// (1 − metallic)`, of at least ½ with a volume.
fn transmits([metallic, transmission]: [f32; 2], thin: bool) -> bool {
    if thin {
        transmission > 0.0 && metallic < 0.5
    } else {
        transmission * (1.0 - metallic) >= 0.5
    }
}

/// The BSDF a material's factors map to (`metallic, roughness,
/// transmission, ior`, whether a transmissive material is `thin`-walled —
/// no `KHR_materials_volume` or its thicknessFactor 0 — and
/// `KHR_materials_specular`'s factor and colour), with a note where it is
/// approximated; a mirror made by `ior` 0 turns `base_color` white.
///
/// - thin-walled with transmission ([`transmits`]): the thin wall,
///   KHR_materials_transmission's model — Fresnel reflection, smooth or
///   GGX, over the transmission factor's mix of transmission tinted by
///   the base colour (straight through when smooth, the mirrored GGX lobe
///   when rough) and the diffuse base; a metallic factor is ignored (noted);
/// - transmission ≥ 0.5 with a volume: the solid dielectric, smooth, or
///   rough (Walter et al.) when `alpha = roughness² ≥ ALPHA_MIN`; less
///   is ignored (noted: a partly diffuse solid is not modelled);
/// - metallic 0, roughness 1, no specular extension: Lambertian. glTF's
///   Appendix B adds a 4 % GGX lobe at α = 1 here, itself nearly diffuse;
///   dropping it keeps every diffuse scene exactly Lambertian, which the
///   photon methods store photons on and gather at;
/// - metallic 1 and α = roughness² below `ALPHA_MIN`: the perfect mirror
///   of reflectance baseColor (exact for a white metal; Schlick's rise
///   towards grazing is dropped for a coloured one);
/// - otherwise the metallic-roughness BSDF (GGX), with α raised to
///   `ALPHA_MIN` when smaller (noted: a smooth coat over diffuse).
fn bsdf_kind(
    [metallic, roughness, transmission, ior]: [f32; 4],
    thin: bool,
    specular: Option<(f32, Vec3)>,
    base_color: &mut Vec3,
    notes: &mut Vec<String>,
) -> MaterialKind {
    // glTF: transmission replaces the diffuse part of the dielectric BRDF
    // only; a metal is opaque (spec of KHR_materials_transmission).
    let params = || {
        let mut s = format!("metallic {metallic}, roughness {roughness}");
        if transmission > 0.0 {
            s += &format!(", transmission {transmission}");
        }
        s
    };
    if transmits([metallic, transmission], thin) {
        if ior == 0.0 {
            // ior 0: the Fresnel term is 1 everywhere, so all light is
            // reflected by the (white) specular layer and none transmitted.
            notes.push(format!(
                "{} with KHR_materials_ior 0 (Fresnel 1: all light reflected) rendered as a white perfect mirror",
                params()
            ));
            *base_color = Vec3::ONE;
            return MaterialKind::Mirror;
        }
        if thin {
            return thin_wall([metallic, roughness, transmission, ior], params(), notes);
        }
        let rough = roughness * roughness >= ALPHA_MIN;
        if transmission < 1.0 || metallic > 0.0 || (roughness > 0.0 && !rough) {
            let what = if rough { "rough" } else { "smooth" };
            notes.push(format!("{} rendered as a {what} dielectric (ior {ior})", params()));
        }
        if *base_color != Vec3::ONE {
            notes.push(
                "the base colour tint of the transmission is ignored (the dielectric's colour is its attenuation)"
                    .into(),
            );
        }
        return if rough {
            MaterialKind::RoughDielectric { ior, roughness }
        } else {
            MaterialKind::Dielectric { ior }
        };
    }
    if transmission > 0.0 && !thin && metallic < 1.0 {
        notes.push(format!(
            "{} rendered opaque (transmission below 0.5 with KHR_materials_volume is ignored)",
            params()
        ));
    }
    let (specular, specular_color) = specular.unwrap_or((1.0, Vec3::ONE));
    let kind = MaterialKind::from_factors(metallic, roughness, ior, specular, specular_color);
    match kind {
        MaterialKind::Mirror if roughness > 0.0 => {
            notes.push(format!("{} rendered as a perfect mirror", params()));
        }
        MaterialKind::MetallicRoughness { .. } if roughness * roughness < ALPHA_MIN => {
            notes.push(format!(
                "{} rendered with roughness {} (a smooth coat over diffuse is not a delta lobe here)",
                params(),
                ALPHA_MIN.sqrt()
            ));
        }
        _ => {}
    }
    kind
}

/// The thin wall of a transmissive material without a volume, with notes
/// for what it leaves out (`params` names the factors).
fn thin_wall(
    [metallic, roughness, transmission, ior]: [f32; 4],
    params: String,
    notes: &mut Vec<String>,
) -> MaterialKind {
    if metallic > 0.0 {
        notes.push(format!(
            "{params} rendered as a dielectric thin wall (the metal lobe is not combined with transmission)"
        ));
    }
    if roughness > 0.0 && roughness * roughness < ALPHA_MIN {
        notes.push(format!(
            "{params} rendered as a smooth thin wall (a mirror and a straight pass-through below roughness {})",
            ALPHA_MIN.sqrt()
        ));
    }
    MaterialKind::ThinDielectric {
        ior,
        roughness,
        transmission,
    }
}

/// Notes for the parts of a material that are not rendered.
fn ignored_features(m: &gltf::Material, notes: &mut Vec<String>) {
    if let Some(t) = m.transmission().and_then(|t| t.transmission_texture()) {
        notes.push(format!(
            "transmissionTexture (texture {}) ignored (factor only)",
            t.texture().index()
        ));
    }
    if let Some(sp) = m.specular()
        && (sp.specular_texture().is_some() || sp.specular_color_texture().is_some())
    {
        notes.push("KHR_materials_specular textures ignored (factors only)".into());
    }
    if m.occlusion_texture().is_some() {
        notes.push("occlusionTexture ignored (the renderer computes occlusion)".into());
    }
}

/// The material's alphaMode with its cutoff and factor; the coverage
/// texture is resolved with the base-colour texture.
fn material_alpha(m: &gltf::Material, name: &str, factor: f32) -> Result<Alpha, String> {
    let mode = match m.alpha_mode() {
        gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
        gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        gltf::material::AlphaMode::Mask => {
            let cutoff = m.alpha_cutoff().unwrap_or(0.5);
            if !(cutoff.is_finite() && cutoff >= 0.0) {
                return Err(format!(
                    "material \"{name}\" has alphaCutoff {cutoff}; it must be a finite number ≥ 0 (default 0.5). \
                     Fix the material."
                ));
            }
            AlphaMode::Mask { cutoff }
        }
    };
    Ok(Alpha {
        mode,
        factor,
        texture: None,
    })
}
