//! `cargo xtask farm`: the farm recipes of `docs/farm.md` end to end —
//! builds the release binary, then runs `tests/farm/run.sh` with it (the
//! Kubernetes manifests' commands run locally, and the Slurm scripts on a
//! real one-node Slurm that the script installs, starts and stops).

use crate::CliError;
use sl_testkit::workspace_root;
use std::path::PathBuf;
use std::process::Command;

/// `farm [--bin PATH]`: with `--bin`, runs the recipes with that binary
/// instead of building the release one.
pub fn cmd_farm(args: &[String]) -> Result<(), CliError> {
    let root = workspace_root();
    let mut bin = None;
    let mut args = args.iter();
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--bin" => bin = Some(PathBuf::from(crate::flag_value(&mut args, "--bin")?)),
            other => return Err(CliError::Usage(format!("farm: unknown argument `{other}`"))),
        }
    }
    let bin = match bin {
        Some(b) => b,
        None => crate::release_binary()?,
    };
    let status = Command::new("bash")
        .arg(root.join("tests/farm/run.sh"))
        .arg(&bin)
        .status()
        .map_err(|e| CliError::Failed(format!("cannot run bash tests/farm/run.sh: {e}")))?;
    if status.success() {
        Ok(())
    } else {
        Err(CliError::Failed("the farm recipes failed (see above)".into()))
    }
}
