//! The boundary of an open mesh: the loops of edges that only one triangle uses (a hand model's
//! wrist opening, which the hand loaders close with a fan).

use std::collections::{HashMap, HashSet};

/// Every boundary loop of at least three vertices, each running opposite to its triangles'
/// edges (so a fan `[loop[k], loop[k + 1], centre]` continues the surface's orientation). Loops
/// start at their smallest vertex not yet visited, in increasing order.
pub fn boundary_loops(faces: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in faces {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    // Boundary edges: used once, never in reverse. The loop runs opposite to them.
    let mut next: HashMap<u32, u32> = HashMap::new();
    for &(a, b) in directed.keys() {
        if !directed.contains_key(&(b, a)) {
            next.insert(b, a);
        }
    }
    let mut seen = HashSet::new();
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort();
    let mut loops = Vec::new();
    for start in starts {
        if seen.contains(&start) {
            continue;
        }
        let mut lp = vec![start];
        seen.insert(start);
        let mut v = start;
        while let Some(&w) = next.get(&v) {
            if w == start || seen.contains(&w) {
                break;
            }
            lp.push(w);
            seen.insert(w);
            v = w;
        }
        if lp.len() >= 3 {
            loops.push(lp);
        }
    }
    loops
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_open_box_has_one_loop_and_a_closed_one_none() {
        // A unit cube's 12 triangles, outward; dropping the top two leaves the top square open.
        let cube: Vec<[u32; 3]> = vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ];
        assert!(boundary_loops(&cube).is_empty());
        let open: Vec<[u32; 3]> = cube.iter().copied().filter(|t| *t != [4, 5, 6] && *t != [4, 6, 7]).collect();
        let loops = boundary_loops(&open);
        assert_eq!(loops.len(), 1);
        let mut lp = loops[0].clone();
        assert_eq!(lp[0], 4);
        // The fan continues the orientation: its edges run opposite to the open edges.
        for k in 0..lp.len() {
            let (a, b) = (lp[k], lp[(k + 1) % lp.len()]);
            assert!(open.iter().any(|t| (0..3).any(|i| t[i] == b && t[(i + 1) % 3] == a)), "{a}->{b}");
        }
        lp.sort();
        assert_eq!(lp, vec![4, 5, 6, 7]);
    }
}
