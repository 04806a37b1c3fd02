//! Embeds an rpath to libtorch in the `firefront` binary, so that it runs without
//! `LD_LIBRARY_PATH`. The directory comes from firefront-learn's build script
//! (`DEP_FIREFRONT_LEARN_TORCH_LIB`, which it got from torch-sys); `cargo:rustc-link-arg` from a
//! library does not reach the binaries of other packages, hence this script.

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_FIREFRONT_LEARN_TORCH_LIB");
    if let Ok(dir) = std::env::var("DEP_FIREFRONT_LEARN_TORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
