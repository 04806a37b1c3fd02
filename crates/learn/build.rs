//! Makes every binary that links libtorch find it without `LD_LIBRARY_PATH`.
//!
//! torch-sys (built with `LIBTORCH_USE_PYTORCH=1`, libtorch from the project's `.venv`) tells
//! its direct dependents the libtorch directory as `DEP_TCH_LIBTORCH_LIB`. This script
//! 1. embeds an rpath to it in this crate's own tests, benches and examples
//!    (`cargo:rustc-link-arg` only reaches the targets of the package that emits it), and
//! 2. passes the directory on as `DEP_FIREFRONT_LEARN_TORCH_LIB` (this package `links =
//!    "firefront_learn"`), which the build script of each binary crate that depends on this one
//!    (crates/cli) turns into its own rpath link argument.

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
        println!("cargo:torch_lib={dir}");
    }
}
