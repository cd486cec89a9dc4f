//! `cargo xtask reference` and `cargo xtask regress`: command-line glue
//! over `sl_measure::reference` and `sl_measure::regress` (the tests call the
//! same library code).

use crate::{CliError, flag_value, workspace_root};
use sl_measure::reference::{render_reference, write_reference};
use sl_measure::regress;
use std::path::PathBuf;

/// `reference CONFIG [--spp N] [--set KEY=VALUE]... [--out REF.exr]`.
pub fn cmd_reference(args: &[String]) -> Result<(), CliError> {
    let (mut config, mut spp, mut sets, mut out) = (None, 1024u32, Vec::new(), None);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--spp" => {
                spp = flag_value(&mut it, "--spp")?
                    .parse()
                    .map_err(|_| CliError::Usage("--spp needs a whole number of samples per pixel".into()))?
            }
            "--set" => sets.push(flag_value(&mut it, "--set")?),
            "--out" => out = Some(PathBuf::from(flag_value(&mut it, "--out")?)),
            f if f.starts_with('-') => return Err(CliError::Usage(format!("reference: unknown option `{f}`"))),
            c if config.is_none() => config = Some(PathBuf::from(c)),
            c => return Err(CliError::Usage(format!("reference: one config only (also got `{c}`)"))),
        }
    }
    let config = config.ok_or_else(|| CliError::Usage("reference needs a SCENE_CONFIG.toml".into()))?;
    let out = out.unwrap_or_else(|| {
        let stem = config.file_stem().unwrap_or_default().to_string_lossy().into_owned();
        workspace_root().join("out/references").join(format!("{stem}.exr"))
    });
    let r = render_reference(&config, &sets, spp).map_err(|e| CliError::Failed(e.into()))?;
    write_reference(&r, &out).map_err(|e| CliError::Failed(e.into()))?;
    println!(
        "wrote {} ({} spp in two halves; halves relMSE {:.4e}, estimated own relMSE {:.4e}) and {}",
        out.display(),
        r.provenance["spp"],
        r.halves_relmse,
        r.estimated_relmse(),
        out.with_extension("json").display()
    );
    Ok(())
}

/// `regress [--bless] [--spp N] [--out DIR] [NAME...]`.
pub fn cmd_regress(args: &[String]) -> Result<(), CliError> {
    let root = workspace_root();
    let (mut bless, mut spp, mut out, mut names) = (false, 4096u32, root.join("out/regress"), Vec::new());
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--bless" => bless = true,
            "--spp" => {
                spp = flag_value(&mut it, "--spp")?
                    .parse()
                    .map_err(|_| CliError::Usage("--spp needs a whole number".into()))?
            }
            "--out" => out = PathBuf::from(flag_value(&mut it, "--out")?),
            f if f.starts_with('-') => return Err(CliError::Usage(format!("regress: unknown option `{f}`"))),
            n => names.push(n.to_owned()),
        }
    }
    let mut cases = regress::cases(&root).map_err(|e| CliError::Failed(e.into()))?;
    if !names.is_empty() {
        cases.retain(|c| names.contains(&c.name));
    }
    let mut results = Vec::new();
    for case in &cases {
        let r = if bless {
            regress::bless_case(case, spp)
        } else {
            regress::run_case(case)
        }
        .map_err(|e| CliError::Failed(e.into()))?;
        println!(
            "{:<20} relMSE {:.3e} threshold {:.3e} {}",
            case.name,
            r.error.relmse,
            r.threshold,
            if r.passed() { "pass" } else { "FAIL" }
        );
        results.push(r);
    }
    let report = regress::write_report(&results, &out).map_err(|e| CliError::Failed(e.into()))?;
    println!("wrote {}", report.display());
    let failed: Vec<_> = results
        .iter()
        .filter(|r| !r.passed())
        .map(|r| r.case.name.clone())
        .collect();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(CliError::Failed(format!(
            "{} of {} regression renders exceed their threshold: {} (see {})",
            failed.len(),
            results.len(),
            failed.join(", "),
            report.display()
        )))
    }
}
