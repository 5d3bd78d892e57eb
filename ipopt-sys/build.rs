//! Finds Debian's Ipopt with pkg-config and generates bindings to its C interface and to
//! the MA27 slot of its HSL loader.
//!
//! Only `-lipopt` is linked: Debian's `ipopt.pc` also lists `-llapack -lblas`, which need
//! the -dev packages of those libraries, while `libipopt.so` records its own dependencies.

use std::env;
use std::path::PathBuf;

const HELP: &str =
    "install them with: apt-get install -y coinor-libipopt-dev libclang-dev pkg-config";

fn main() {
    println!("cargo:rerun-if-changed=wrapper.h");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");

    let lib = match pkg_config::Config::new()
        .cargo_metadata(false)
        .env_metadata(true)
        .probe("ipopt")
    {
        Ok(lib) => lib,
        Err(e) => {
            eprintln!("ipopt-sys: Ipopt was not found by pkg-config ({e}).\n{HELP}");
            panic!("ipopt-sys: Ipopt (pkg-config module `ipopt`) not found; {HELP}");
        }
    };
    for dir in &lib.link_paths {
        println!("cargo:rustc-link-search=native={}", dir.display());
    }
    println!("cargo:rustc-link-lib=dylib=ipopt");
    println!("cargo:version={}", lib.version);
    println!("cargo:rustc-env=IPOPT_SYS_IPOPT_VERSION={}", lib.version);

    // The header includes <coin/...> and "IpReturnCodes.h" from its own folder.
    let mut builder = bindgen::Builder::default()
        .header("wrapper.h")
        .allowlist_function("CreateIpoptProblem")
        .allowlist_function("FreeIpoptProblem")
        .allowlist_function("AddIpopt(Str|Num|Int)Option")
        .allowlist_function("OpenIpoptOutputFile")
        .allowlist_function("SetIpoptProblemScaling")
        .allowlist_function("SetIntermediateCallback")
        .allowlist_function("IpoptSolve")
        .allowlist_type("Eval_.*_CB")
        .allowlist_type("Intermediate_CB")
        .allowlist_type("ApplicationReturnStatus")
        .allowlist_type("AlgorithmMode")
        // The HSL loader's MA27 slot (coin/HSLLoader.h): a process can register its own
        // MA27-compatible routines there and run Ipopt with `linear_solver ma27`.
        .allowlist_function("LSL_setMA27")
        .allowlist_function("LSL_isMA27available")
        .allowlist_type("ma27(ad|bd|cd|id)_t")
        // Constants, never a Rust enum: an unknown code from the library must not be UB.
        .constified_enum_module("ApplicationReturnStatus")
        .constified_enum_module("AlgorithmMode")
        .layout_tests(false)
        .parse_callbacks(Box::new(bindgen::CargoCallbacks::new()));
    for inc in &lib.include_paths {
        builder = builder.clang_arg(format!("-I{}", inc.display()));
    }
    builder = builder.clang_arg("-I/usr/include/coin");
    let bindings =
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| builder.generate())) {
            Ok(Ok(b)) => b,
            Ok(Err(e)) => panic!(
            "ipopt-sys: bindgen failed on coin/IpStdCInterface.h or coin/HSLLoader.h ({e}); {HELP}"
        ),
            Err(_) => panic!("ipopt-sys: bindgen could not load libclang; {HELP}"),
        };
    let out = PathBuf::from(env::var("OUT_DIR").expect("OUT_DIR set by cargo"));
    bindings
        .write_to_file(out.join("bindings.rs"))
        .expect("ipopt-sys: could not write bindings.rs");
}
