fn main() {
    std::process::exit(nurbslice::cli::main());
}
