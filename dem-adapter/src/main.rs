//! `dem-adapter`: serves one coupled run over the protocol, or runs DEM-only scenes.

fn main() {
    eprintln!("dem-adapter: not built yet");
    std::process::exit(2);
}
