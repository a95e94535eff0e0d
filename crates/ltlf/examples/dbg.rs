//! scratch
fn main() {
    let fam = std::env::args().nth(1).unwrap();
    let n: usize = std::env::args().nth(2).unwrap().parse().unwrap();
    let reps: usize = std::env::args().nth(3).map_or(5, |s| s.parse().unwrap());
    let mut parts: Vec<String> = (1..=n).map(|i| format!("F a{i}")).collect();
    if fam == "study" {
        parts.extend((1..=n).map(|i| format!("G !(a{i} && b{i})")));
    }
    let f = ltlf::parse(&parts.join(" && ")).unwrap();
    let mut times = Vec::new();
    for _ in 0..reps {
        let t = std::time::Instant::now();
        let d = ltlf::Dfa::from_formula(&f).unwrap();
        times.push(t.elapsed().as_secs_f64());
        assert!(d.num_states() >= 1 << n);
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!("{fam} n={n}: min {:.1} ms, median {:.1} ms", times[0] * 1e3, times[reps / 2] * 1e3);
}
