//! Records the build's provenance (crate version, git commit, Ipopt version) so that every
//! report the tools write can say what produced it. See `lbmpc::provenance`.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some();
    // Ipopt's version comes from ipopt-sys's build script through `links = "ipopt"`.
    let ipopt = std::env::var("DEP_IPOPT_VERSION").unwrap_or_else(|_| "unknown".into());
    println!("cargo:rustc-env=LBMPC_GIT_COMMIT={commit}");
    println!("cargo:rustc-env=LBMPC_GIT_DIRTY={dirty}");
    println!("cargo:rustc-env=LBMPC_IPOPT_VERSION={ipopt}");
    // Watch what moves HEAD: the HEAD file, the index, the branch's ref and packed-refs.
    // `--git-path` resolves each where it lives (a worktree keeps HEAD and its index in
    // its own git directory but refs in the common one); a path that does not exist is
    // not watched, since cargo would then rerun this script on every build.
    let head_ref = git(&["symbolic-ref", "-q", "HEAD"]);
    let watched = ["HEAD", "index", "packed-refs"]
        .into_iter()
        .map(str::to_string)
        .chain(head_ref);
    for name in watched {
        if let Some(path) = git(&["rev-parse", "--git-path", &name]) {
            if std::path::Path::new(&path).exists() {
                println!("cargo:rerun-if-changed={path}");
            }
        }
    }
    // Edits to the library mark the build dirty even before they are staged (cargo
    // re-runs this script when any file under src/ changes).
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=build.rs");
}
