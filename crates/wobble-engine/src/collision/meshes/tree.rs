//! A bounding-volume hierarchy over a mesh's triangles, asked for the triangles whose boxes
//! meet a query box. It is built as a binary tree split at medians, each leaf a run of a few
//! triangles, then flattened three levels at a time into nodes of up to [`WIDTH`] children,
//! whose boxes a walk tests together.
//!
//! The triangles are stored in the order of the tree's leaves, left to right, so that a walk
//! that visits each node's children left to right meets them in ascending order: the contact
//! formula goes through them in that order whichever box asked.

use glam::{Vec3, Vec3A, Vec4};

/// The most triangles a leaf holds.
const LEAF_SIZE: usize = 4;

/// The most children a node of the walked tree has: three levels of the binary tree.
const WIDTH: usize = 8;

/// The children of a node in groups of four, one [`Vec4`] of a coordinate to a group.
const GROUPS: usize = WIDTH / 4;

/// More levels than a binary tree split at medians has: its depth depends on the triangle count
/// alone, not on where they lie, and is below `log2` of the most triangles a mesh holds (`u32`
/// indices) plus one.
const DEEPEST_BINARY: usize = 33;

/// The most entries the walk's stack holds: each node visited replaces its own entry with at
/// most [`WIDTH`] children, and the walked tree is a third as deep as the binary one.
const DEEPEST: usize = (WIDTH - 1) * DEEPEST_BINARY.div_ceil(3) + 1;

/// One node of the binary tree the walked tree is built from: its box, and either a run of
/// triangles (a leaf) or two children, the first right after it.
#[derive(Clone, Copy, Debug)]
struct BinaryNode {
    lo: Vec3,
    hi: Vec3,
    /// A leaf's first triangle; an inner node's right child.
    first_or_right: u32,
    /// A leaf's triangle count; zero for an inner node.
    count: u32,
}

/// One node of the walked tree: the boxes of up to [`WIDTH`] children, one coordinate of four
/// children to a vector so that a few comparisons test them all, and what each child is.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Node {
    lo: [[Vec4; GROUPS]; 3],
    hi: [[Vec4; GROUPS]; 3],
    children: [Child; WIDTH],
    /// The children in use (bit `k` for child `k`): the others meet nothing, not even a query
    /// over all space.
    used: u32,
}

/// A child of a [`Node`]: a run of `count` triangles from `first` (a leaf), or with `count`
/// zero the node at index `first` (a child not in use is `{ first: 0, count: 0 }`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Child {
    first: u32,
    count: u32,
}

/// The tree, over boxes given in any order, with each box kept in the order the triangles are
/// stored in (the leaves' order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleTree {
    nodes: Vec<Node>,
    /// The box that holds every triangle.
    bounds: Option<(Vec3, Vec3)>,
    /// Each triangle's box (lowest and highest corner), in the stored order.
    boxes: Vec<(Vec3A, Vec3A)>,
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
    /// Each node of the binary tree splits its boxes at the median of their centres along the
    /// longest side of the centres' bounds (ties broken by index, so the build is the same on
    /// every run).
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
        let mut binary = Vec::with_capacity(2 * boxes.len() / LEAF_SIZE + 1);
        if !items.is_empty() {
            split(&mut binary, &mut items, 0);
        }
        let mut tree = Self {
            nodes: Vec::with_capacity(binary.len() / WIDTH + 1),
            bounds: binary.first().map(|root| (root.lo, root.hi)),
            boxes: items.iter().map(|item| (item.lo.into(), item.hi.into())).collect(),
        };
        if !binary.is_empty() {
            tree.flatten(&binary, 0);
        }
        (tree, items.iter().map(|item| item.index).collect())
    }

    /// Adds the node whose children are binary node `root`'s descendants three levels down
    /// (or the leaves above them), left to right, and the nodes below it; returns its index.
    fn flatten(&mut self, binary: &[BinaryNode], root: usize) -> u32 {
        let mut level = vec![root];
        for _ in 0..3 {
            level = level
                .iter()
                .flat_map(|&n| {
                    let node = &binary[n];
                    if node.count > 0 {
                        vec![n]
                    } else {
                        vec![n + 1, node.first_or_right as usize]
                    }
                })
                .collect();
        }
        let index = self.nodes.len();
        self.nodes.push(Node {
            lo: [[Vec4::INFINITY; GROUPS]; 3],
            hi: [[Vec4::NEG_INFINITY; GROUPS]; 3],
            children: [Child::default(); WIDTH],
            used: (1 << level.len()) - 1,
        });
        for (k, &n) in level.iter().enumerate() {
            let node = binary[n];
            let child = if node.count > 0 {
                Child {
                    first: node.first_or_right,
                    count: node.count,
                }
            } else {
                Child {
                    first: self.flatten(binary, n),
                    count: 0,
                }
            };
            let parent = &mut self.nodes[index];
            for axis in 0..3 {
                parent.lo[axis][k / 4][k % 4] = node.lo[axis];
                parent.hi[axis][k / 4][k % 4] = node.hi[axis];
            }
            parent.children[k] = child;
        }
        index as u32
    }

    /// The triangles (by their stored index) whose boxes meet `lo..=hi`, in ascending order,
    /// from triangle `first` on.
    #[inline(always)]
    pub fn meeting(&self, lo: Vec3, hi: Vec3, first: u32) -> Meeting<'_> {
        let root_meets = self
            .bounds
            .is_some_and(|(root_lo, root_hi)| meets((root_lo.into(), root_hi.into()), lo.into(), hi.into()));
        Meeting {
            nodes: &self.nodes,
            boxes: &self.boxes,
            lo: lo.into(),
            hi: hi.into(),
            first,
            stack: [Child::default(); DEEPEST],
            depth: usize::from(root_meets),
            run: 0..0,
        }
    }

    /// The box of the triangle stored `t`-th (`t` below the number of boxes the tree was built
    /// over).
    #[inline(always)]
    pub fn triangle_box(&self, t: usize) -> (Vec3, Vec3) {
        let (lo, hi) = self.boxes[t];
        (lo.into(), hi.into())
    }

    /// The box that holds every triangle; `None` for an empty tree.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.bounds
    }
}

/// Adds the binary node over `items` (which start at triangle `offset`) and its subtree to
/// `nodes`, reordering `items` into leaf order.
fn split(nodes: &mut Vec<BinaryNode>, items: &mut [Item], offset: u32) {
    let (lo, hi) = items
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), item| {
            (lo.min(item.lo), hi.max(item.hi))
        });
    let node = nodes.len();
    nodes.push(BinaryNode {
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
    split(nodes, left, offset);
    let right_node = nodes.len() as u32;
    split(nodes, right, offset + middle as u32);
    nodes[node].first_or_right = right_node;
    nodes[node].count = 0;
}

/// Whether the box `(box_lo, box_hi)` meets `lo..=hi`.
#[inline(always)]
pub(super) fn meets((box_lo, box_hi): (Vec3A, Vec3A), lo: Vec3A, hi: Vec3A) -> bool {
    (box_lo.cmple(hi) & box_hi.cmpge(lo)).all()
}

impl Node {
    /// The children whose boxes meet `lo..=hi` (bit `k` for child `k`), all tested at once.
    #[inline(always)]
    fn children_meeting(&self, lo: Vec3A, hi: Vec3A) -> u32 {
        let (lo, hi) = (lo.to_array().map(Vec4::splat), hi.to_array().map(Vec4::splat));
        let mut bits = 0;
        for group in 0..GROUPS {
            let below =
                self.lo[0][group].cmple(hi[0]) & self.lo[1][group].cmple(hi[1]) & self.lo[2][group].cmple(hi[2]);
            let above =
                self.hi[0][group].cmpge(lo[0]) & self.hi[1][group].cmpge(lo[1]) & self.hi[2][group].cmpge(lo[2]);
            bits |= (below & above).bitmask() << (4 * group);
        }
        bits & self.used
    }
}

/// The walk of [`TriangleTree::meeting`]: depth first, each node's children left to right, each
/// entry on the stack a child whose box meets the query's (the root to start with).
pub struct Meeting<'a> {
    nodes: &'a [Node],
    boxes: &'a [(Vec3A, Vec3A)],
    lo: Vec3A,
    hi: Vec3A,
    first: u32,
    stack: [Child; DEEPEST],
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
            let child = self.stack[self.depth];
            if child.count > 0 {
                let end = child.first + child.count;
                self.run = child.first.max(self.first)..end.max(self.first);
                continue;
            }
            // The children that meet the query go onto the stack, the last one first, so that
            // they come off it left to right.
            let node = &self.nodes[child.first as usize];
            let mut bits = node.children_meeting(self.lo, self.hi);
            while bits != 0 {
                let k = (u32::BITS - 1 - bits.leading_zeros()) as usize;
                bits &= !(1 << k);
                self.stack[self.depth] = node.children[k];
                self.depth += 1;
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

    /// A query over all space (a path that is not finite asks for one) gives every triangle
    /// once, in order, in a tree with nodes whose children are not all in use; a query with a
    /// NaN bound gives none.
    #[test]
    fn a_query_over_all_space_gives_every_triangle_once() {
        for count in [0usize, 1, 3, 4, 5, 9, 37, 1000] {
            let boxes: Vec<(Vec3, Vec3)> = (0..count)
                .map(|i| {
                    let c = Vec3::new(i as f32, (i % 7) as f32, 0.0);
                    (c, c + Vec3::ONE)
                })
                .collect();
            let (tree, _) = TriangleTree::build(&boxes);
            let found: Vec<u32> = tree.meeting(Vec3::NEG_INFINITY, Vec3::INFINITY, 0).collect();
            assert_eq!(found, (0..count as u32).collect::<Vec<_>>(), "{count} triangles");
            let nan = Vec3::new(f32::NAN, 0.0, 0.0);
            assert_eq!(tree.meeting(nan, Vec3::INFINITY, 0).count(), 0, "{count} triangles");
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
        fn depth(tree: &TriangleTree, node: u32) -> usize {
            let node = &tree.nodes[node as usize];
            let used = (0..WIDTH).filter(|k| node.used >> k & 1 == 1).map(|k| node.children[k]);
            1 + used
                .filter(|child| child.count == 0)
                .map(|child| depth(tree, child.first))
                .max()
                .unwrap_or(0)
        }
        let leaves: u32 = tree
            .nodes
            .iter()
            .flat_map(|n| n.children)
            .map(|child| child.count)
            .sum();
        assert_eq!(leaves, 100_000, "every triangle in one leaf");
        assert!(depth(&tree, 0) <= 5, "depth {}", depth(&tree, 0));
    }
}
