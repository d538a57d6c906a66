//! A bounding-volume hierarchy over a mesh's triangles: a binary tree of boxes, each leaf a run
//! of a few triangles, asked for the triangles whose boxes meet a query box.
//!
//! The triangles are stored in the order of the tree's leaves, left to right, so that a walk
//! that visits the left child first meets them in ascending order: the contact formula goes
//! through them in that order whichever box asked.

use glam::Vec3;

/// The most triangles a leaf holds.
const LEAF_SIZE: usize = 4;

/// The deepest the walk's stack goes: a tree split at medians is about `log2(triangles)` deep.
const DEEPEST: usize = 64;

/// One node of the tree: its box, and either a run of triangles (a leaf) or two children, the
/// first right after it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// A leaf's first triangle; an inner node's right child.
    first_or_right: u32,
    /// A leaf's triangle count; zero for an inner node.
    count: u32,
}

/// The tree, over boxes given in any order, with each box kept in the order the triangles are
/// stored in (the leaves' order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleTree {
    nodes: Vec<Node>,
    /// Each triangle's box (lowest and highest corner), in the stored order.
    boxes: Vec<(Vec3, Vec3)>,
}

/// A box to place in the tree: its bounds and its index among the boxes given.
#[derive(Clone, Copy)]
struct Item {
    lo: Vec3,
    hi: Vec3,
    index: u32,
}

impl Item {
    fn centre(&self) -> Vec3 {
        (self.lo + self.hi) * 0.5
    }
}

impl TriangleTree {
    /// Builds the tree over `boxes` (lowest and highest corners) and returns it with the order
    /// the triangles are to be stored in: `order[k]` is the index among `boxes` of the k-th.
    /// Each node splits its boxes at the median of their centres along the longest side of the
    /// centres' bounds (ties broken by index, so the build is the same on every run).
    pub fn build(boxes: &[(Vec3, Vec3)]) -> (Self, Vec<u32>) {
        let mut items: Vec<Item> = boxes
            .iter()
            .enumerate()
            .map(|(i, &(lo, hi))| Item {
                lo,
                hi,
                index: i as u32,
            })
            .collect();
        let mut tree = Self {
            nodes: Vec::with_capacity(2 * boxes.len() / LEAF_SIZE + 1),
            boxes: Vec::new(),
        };
        if !items.is_empty() {
            tree.split(&mut items, 0);
        }
        tree.boxes = items.iter().map(|item| (item.lo, item.hi)).collect();
        (tree, items.iter().map(|item| item.index).collect())
    }

    /// Adds the node over `items` (which start at triangle `offset`) and its subtree, reordering
    /// `items` into leaf order.
    fn split(&mut self, items: &mut [Item], offset: u32) {
        let (lo, hi) = items
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), item| {
                (lo.min(item.lo), hi.max(item.hi))
            });
        let node = self.nodes.len();
        self.nodes.push(Node {
            lo,
            hi,
            first_or_right: offset,
            count: items.len() as u32,
        });
        if items.len() <= LEAF_SIZE {
            return;
        }
        let (centre_lo, centre_hi) = items
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), item| {
                (lo.min(item.centre()), hi.max(item.centre()))
            });
        let extent = centre_hi - centre_lo;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let middle = items.len() / 2;
        items.select_nth_unstable_by(middle, |p, q| {
            p.centre()[axis]
                .total_cmp(&q.centre()[axis])
                .then(p.index.cmp(&q.index))
        });
        let (left, right) = items.split_at_mut(middle);
        self.split(left, offset);
        let right_node = self.nodes.len() as u32;
        self.split(right, offset + middle as u32);
        self.nodes[node].first_or_right = right_node;
        self.nodes[node].count = 0;
    }

    /// The triangles (by their stored index) whose boxes meet `lo..=hi`, in ascending order,
    /// from triangle `first` on.
    #[inline(always)]
    pub fn meeting(&self, lo: Vec3, hi: Vec3, first: u32) -> Meeting<'_> {
        let root_meets = self.nodes.first().is_some_and(|root| meets((root.lo, root.hi), lo, hi));
        Meeting {
            nodes: &self.nodes,
            boxes: &self.boxes,
            lo,
            hi,
            first,
            stack: [0; DEEPEST],
            depth: usize::from(root_meets),
            run: 0..0,
        }
    }

    /// The box of the triangle stored `t`-th (`t` below the number of boxes the tree was built
    /// over).
    #[inline(always)]
    pub fn triangle_box(&self, t: usize) -> (Vec3, Vec3) {
        self.boxes[t]
    }

    /// The box that holds every triangle; `None` for an empty tree.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.nodes.first().map(|node| (node.lo, node.hi))
    }
}

/// Whether the box `(box_lo, box_hi)` meets `lo..=hi`.
#[inline(always)]
fn meets((box_lo, box_hi): (Vec3, Vec3), lo: Vec3, hi: Vec3) -> bool {
    box_lo.cmple(hi).all() && box_hi.cmpge(lo).all()
}

/// The walk of [`TriangleTree::meeting`]: depth first, the left child first, each node on the
/// stack one whose box meets the query's.
pub struct Meeting<'a> {
    nodes: &'a [Node],
    boxes: &'a [(Vec3, Vec3)],
    lo: Vec3,
    hi: Vec3,
    first: u32,
    stack: [u32; DEEPEST],
    depth: usize,
    /// What is left of the leaf being listed.
    run: std::ops::Range<u32>,
}

impl Iterator for Meeting<'_> {
    type Item = u32;

    #[inline(always)]
    fn next(&mut self) -> Option<u32> {
        loop {
            for t in self.run.by_ref() {
                if meets(self.boxes[t as usize], self.lo, self.hi) {
                    return Some(t);
                }
            }
            if self.depth == 0 {
                return None;
            }
            self.depth -= 1;
            let index = self.stack[self.depth];
            let node = &self.nodes[index as usize];
            if node.count > 0 {
                let end = node.first_or_right + node.count;
                self.run = node.first_or_right.max(self.first)..end.max(self.first);
                continue;
            }
            // The children that meet the query go onto the stack, the right one first, so that
            // the left one is walked first.
            for child in [node.first_or_right, index + 1] {
                let child_node = &self.nodes[child as usize];
                if meets((child_node.lo, child_node.hi), self.lo, self.hi) {
                    self.stack[self.depth] = child;
                    self.depth += 1;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The walk lists, in ascending order, exactly the boxes a brute-force test finds.
        #[test]
        fn the_walk_finds_what_brute_force_finds(
            raw in prop::collection::vec(((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), (0.0f32..0.3, 0.0f32..0.3, 0.0f32..0.3)), 1..400),
            query in ((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), (0.0f32..0.8, 0.0f32..0.8, 0.0f32..0.8)),
            first in 0u32..50,
        ) {
            let boxes: Vec<(Vec3, Vec3)> = raw
                .iter()
                .map(|&(c, s)| { let c = Vec3::from(c); (c, c + Vec3::from(s)) })
                .collect();
            let (tree, order) = TriangleTree::build(&boxes);
            let mut sorted = order.clone();
            sorted.sort_unstable();
            prop_assert_eq!(sorted, (0..boxes.len() as u32).collect::<Vec<_>>());
            let lo = Vec3::from(query.0);
            let hi = lo + Vec3::from(query.1);
            let found: Vec<u32> = tree.meeting(lo, hi, first).collect();
            let expected: Vec<u32> = (first..boxes.len() as u32)
                .filter(|&t| {
                    let (blo, bhi) = boxes[order[t as usize] as usize];
                    blo.cmple(hi).all() && bhi.cmpge(lo).all()
                })
                .collect();
            prop_assert_eq!(found, expected);
        }
    }

    #[test]
    fn a_large_tree_stays_shallow() {
        let boxes: Vec<(Vec3, Vec3)> = (0..100_000)
            .map(|i| {
                let c = Vec3::new((i % 317) as f32, 0.0, (i / 317) as f32);
                (c, c + Vec3::ONE)
            })
            .collect();
        let (tree, _) = TriangleTree::build(&boxes);
        fn depth(tree: &TriangleTree, node: usize) -> usize {
            let n = &tree.nodes[node];
            if n.count > 0 {
                1
            } else {
                1 + depth(tree, node + 1).max(depth(tree, n.first_or_right as usize))
            }
        }
        assert!(depth(&tree, 0) < 24, "depth {}", depth(&tree, 0));
    }
}
