//! Balanced assignment of participants to the study's conditions.
//!
//! A cell is one scene x one location instruction x one order of the norms. The orders are the
//! rotations of the protocol's list (a Latin square: every norm comes in every position equally
//! often; for two norms, both orders). Each new participant gets a cell with the fewest
//! participants so far, so the cells never differ by more than one. Among those, the one whose
//! scene, instruction and order have the fewest participants between them (minimisation, as in
//! clinical trials), then the lowest-numbered: the scenes, instructions and orders then stay
//! within one of each other after every participant, not only after every full round.

use crate::protocol::{Instruction, Protocol};

/// One between-subjects condition and one order of the within-subjects norms.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Condition {
    /// The cell's number, 0-based, as stored in the database.
    pub cell: usize,
    /// An index into the protocol's scenes.
    pub scene: usize,
    /// The location instruction.
    pub instruction: Instruction,
    /// The norms in presentation order, as indices into the protocol's norms.
    pub order: Vec<usize>,
    /// Which rotation `order` is.
    pub rotation: usize,
}

/// Every cell of the protocol, numbered scene-major, then instruction, then order.
pub fn cells(protocol: &Protocol) -> Vec<Condition> {
    let k = protocol.norms.len();
    let mut out = Vec::new();
    for scene in 0..protocol.scenes.len() {
        for &instruction in &protocol.instructions {
            for rotation in 0..k {
                out.push(Condition {
                    cell: out.len(),
                    scene,
                    instruction,
                    order: (0..k).map(|i| (i + rotation) % k).collect(),
                    rotation,
                });
            }
        }
    }
    out
}

/// The cell for the next participant, given how many each cell has (`counts[cell]`; missing
/// entries count as 0).
pub fn next(protocol: &Protocol, counts: &[usize]) -> Condition {
    let all = cells(protocol);
    let count = |c: &Condition| counts.get(c.cell).copied().unwrap_or(0);
    let margin = |same: &dyn Fn(&Condition) -> bool| -> usize {
        all.iter().filter(|c| same(c)).map(count).sum()
    };
    all.iter()
        .min_by_key(|c| {
            let marginals = margin(&|o| o.scene == c.scene)
                + margin(&|o| o.instruction == c.instruction)
                + margin(&|o| o.rotation == c.rotation);
            (count(c), marginals, c.cell)
        })
        .cloned()
        .expect("a protocol has at least one scene, instruction and norm")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_has_eight_cells_with_both_orders() {
        let p = Protocol::paper();
        let all = cells(&p);
        assert_eq!(all.len(), 2 * 2 * 2);
        assert_eq!(all[0].order, [0, 1]);
        assert_eq!(all[1].order, [1, 0]);
        assert_eq!(all[2].instruction, Instruction::Largest);
        assert_eq!(all[4].scene, 1);
    }

    #[test]
    fn any_number_of_participants_stays_balanced() {
        let p = Protocol::paper();
        let mut counts = vec![0usize; 8];
        let (mut scenes, mut instructions, mut first) = ([0i32; 2], [0i32; 2], [0i32; 2]);
        for participant in 0..26 {
            let c = next(&p, &counts);
            counts[c.cell] += 1;
            scenes[c.scene] += 1;
            instructions[(c.instruction == Instruction::Largest) as usize] += 1;
            first[c.rotation] += 1;
            let (lo, hi) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
            assert!(hi - lo <= 1, "after {participant}: {counts:?}");
            for margin in [scenes, instructions, first] {
                assert!((margin[0] - margin[1]).abs() <= 1, "{margin:?}");
            }
        }
        // 26 = 3 * 8 + 2: two cells have a fourth participant, opposite in every factor.
        assert_eq!(counts.iter().sum::<usize>(), 26);
        let fourth: Vec<usize> = (0..8).filter(|&c| counts[c] == 4).collect();
        assert_eq!(fourth, [0, 7]);
    }

    #[test]
    fn three_norms_rotate_through_every_position() {
        let text = "norms = [\"euclidean\", \"velocity\", \"acceleration\"]";
        let p = Protocol::from_toml_str(text, "t").unwrap();
        let orders: Vec<Vec<usize>> = cells(&p)[..3].iter().map(|c| c.order.clone()).collect();
        assert_eq!(orders, [vec![0, 1, 2], vec![1, 2, 0], vec![2, 0, 1]]);
    }
}
