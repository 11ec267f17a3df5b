//! The `ankle-mppi` command line: parses arguments and calls the library.
fn main() {
    println!("ankle-mppi");
}
