//! The geofence: what a fence upload (MAV_MISSION_TYPE_FENCE) must be, and whether a position
//! breaches the stored fence. Items are read decoded (local ENU from the origin); the fence is
//! horizontal (an item's altitude is ignored, as PX4 and ArduPilot do), and the vertical limits
//! are parameters (FENCE_ALT_MAX, FENCE_DEPTH_MAX) the caller passes in.
//!
//! - MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION / _EXCLUSION: one item per vertex, param1 the
//!   vertex count (3 or more), a polygon's vertices consecutive (the MAVLink mission protocol's
//!   encoding, which MAVProxy, MAVSDK and QGroundControl send).
//! - MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION / _EXCLUSION: centre at x, y, param1 the radius [m].
//!   A radius of 0 is accepted, kept (downloads return it) and ignored: no shape, as PX4 1.14
//!   and ArduPilot do (MAVSDK's geofence example uploads one as a placeholder).
//!
//! Inside means inside every inclusion shape (the MAVLink definition, "the vehicle must stay
//! within this area", as ArduPilot reads it) and outside every exclusion shape.

use super::item::{NavItem, Place};
use super::store::FenceStore;
use super::validate::{check_position, Refusal};
use super::MissionLimits;
use mavlink::dialects::common::{MavCmd, MavMissionResult};

/// Which limit a position breaches (FENCE_STATUS.breach_type).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Breach {
    /// Above FENCE_ALT_MAX (FENCE_BREACH_MAXALT).
    MaxAltitude,
    /// Deeper than FENCE_DEPTH_MAX (FENCE_BREACH_MINALT: the lowest altitude allowed).
    MaxDepth,
    /// Outside an inclusion or inside an exclusion shape (FENCE_BREACH_BOUNDARY).
    Boundary,
}

impl Breach {
    /// Short words for the STATUSTEXT.
    pub fn name(self) -> &'static str {
        match self {
            Breach::MaxAltitude => "FENCE_ALT_MAX",
            Breach::MaxDepth => "FENCE_DEPTH_MAX",
            Breach::Boundary => "boundary",
        }
    }
}

/// The vertical limits of the fence (None: that limit is off).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VerticalLimits {
    /// Highest allowed height above the home surface [m].
    pub alt_max_m: Option<f32>,
    /// Deepest allowed depth below the surface [m, positive].
    pub depth_max_m: Option<f32>,
}

impl VerticalLimits {
    /// True when either limit is on.
    pub fn any(&self) -> bool {
        self.alt_max_m.is_some() || self.depth_max_m.is_some()
    }
}

fn is_vertex(c: MavCmd) -> bool {
    matches!(
        c,
        MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
            | MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    )
}

fn is_circle(c: MavCmd) -> bool {
    matches!(
        c,
        MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION | MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
    )
}

fn is_inclusion(c: MavCmd) -> bool {
    matches!(
        c,
        MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
            | MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
    )
}

/// Check one fence item (its place in the upload is checked by the caller): a vertex or circle
/// command in a frame with a position, within MIS_MAX_DIST; a vertex count (param1) of at least
/// 3 that fits the store; a finite radius, positive or 0 (ignored). The fence return point is refused
/// (unsupported: RTL goes to the nearest rally point or home).
pub fn validate_item(item: &NavItem, limits: &MissionLimits) -> Result<(), MavMissionResult> {
    use MavMissionResult as R;
    match item.place {
        Place::UnsupportedFrame | Place::NoPosition => {
            return Err(R::MAV_MISSION_UNSUPPORTED_FRAME)
        }
        Place::At(_) => {}
    }
    let p1 = item.param1;
    if is_vertex(item.command) {
        let fits = p1 >= 3.0 && p1 <= FenceStore::CAPACITY as f32 && p1 == libm::floorf(p1);
        if !fits {
            return Err(R::MAV_MISSION_INVALID_PARAM1);
        }
    } else if is_circle(item.command) {
        if !(p1 >= 0.0 && p1.is_finite()) {
            return Err(R::MAV_MISSION_INVALID_PARAM1);
        }
    } else {
        return Err(R::MAV_MISSION_UNSUPPORTED);
    }
    check_position(item, false, limits)
}

/// Check that the vertices of `items` (each already checked by [`validate_item`]) form whole
/// polygons: runs of exactly param1 consecutive vertices of one command. The first item that
/// breaks a polygon is refused with INVALID_PARAM1 (its vertex count does not match).
pub fn validate_polygons<I: IntoIterator<Item = NavItem>>(items: I) -> Result<(), Refusal> {
    let refuse = |seq| Refusal {
        seq,
        result: MavMissionResult::MAV_MISSION_INVALID_PARAM1,
    };
    // (command, vertex count, vertices seen) of the polygon being read.
    let mut open: Option<(MavCmd, f32, u16)> = None;
    let mut last_seq = 0u16;
    for (seq, item) in (0u16..).zip(items) {
        last_seq = seq;
        match open {
            Some((cmd, n, seen)) => {
                if item.command != cmd || item.param1 != n {
                    return Err(refuse(seq));
                }
                let seen = seen + 1;
                open = ((seen as f32) < n).then_some((cmd, n, seen));
            }
            None if is_vertex(item.command) => open = Some((item.command, item.param1, 1)),
            None => {}
        }
    }
    match open {
        Some(_) => Err(refuse(last_seq)),
        None => Ok(()),
    }
}

/// One shape of a stored fence.
#[derive(Clone, Copy, Debug)]
enum Shape<'a> {
    Polygon {
        inclusion: bool,
        vertices: &'a [super::StoredItem],
    },
    Circle {
        inclusion: bool,
        center_enu_m: [f32; 2],
        radius_m: f32,
    },
}

impl Shape<'_> {
    fn inclusion(&self) -> bool {
        match *self {
            Shape::Polygon { inclusion, .. } | Shape::Circle { inclusion, .. } => inclusion,
        }
    }

    /// Whether the horizontal point `p` is inside (even-odd rule for polygons).
    fn contains(&self, p: [f32; 2]) -> bool {
        match *self {
            Shape::Circle {
                center_enu_m: c,
                radius_m,
                ..
            } => libm::hypotf(p[0] - c[0], p[1] - c[1]) <= radius_m,
            Shape::Polygon { vertices, .. } => {
                let mut inside = false;
                let n = vertices.len();
                for i in 0..n {
                    let (Some(a), Some(b)) = (
                        vertices[i].nav.horizontal_enu_m(),
                        vertices[(i + n - 1) % n].nav.horizontal_enu_m(),
                    ) else {
                        continue;
                    };
                    if (a[1] > p[1]) != (b[1] > p[1]) {
                        let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                        if p[0] < x {
                            inside = !inside;
                        }
                    }
                }
                inside
            }
        }
    }
}

/// The shapes of a stored (validated) fence, in upload order.
fn shapes(fence: &FenceStore) -> impl Iterator<Item = Shape<'_>> {
    let items = fence.items();
    let mut i = 0usize;
    core::iter::from_fn(move || {
        while let Some(first) = items.get(i) {
            let nav = &first.nav;
            if is_vertex(nav.command) {
                let n = (nav.param1 as usize).max(1);
                let end = (i + n).min(items.len());
                let shape = Shape::Polygon {
                    inclusion: is_inclusion(nav.command),
                    vertices: &items[i..end],
                };
                i = end;
                return Some(shape);
            }
            i += 1;
            // A zero radius is a placeholder: no shape (validation refused anything below 0).
            let real_circle = is_circle(nav.command) && nav.param1 > 0.0;
            if let (true, Some(c)) = (real_circle, nav.horizontal_enu_m()) {
                return Some(Shape::Circle {
                    inclusion: is_inclusion(nav.command),
                    center_enu_m: c,
                    radius_m: nav.param1,
                });
            }
        }
        None
    })
}

/// Whether the stored fence has any shape to enforce (zero-radius circles are none).
pub fn has_shapes(fence: &FenceStore) -> bool {
    shapes(fence).next().is_some()
}

/// Whether the local ENU point `p` [m] breaches the fence: the vertical limits first (depth,
/// then altitude), then the shapes. None inside everything (or no fence at all).
pub fn breach(fence: &FenceStore, limits: &VerticalLimits, p: [f32; 3]) -> Option<Breach> {
    if limits.depth_max_m.is_some_and(|d| -p[2] > d) {
        return Some(Breach::MaxDepth);
    }
    if limits.alt_max_m.is_some_and(|a| p[2] > a) {
        return Some(Breach::MaxAltitude);
    }
    let xy = [p[0], p[1]];
    shapes(fence)
        .any(|s| s.contains(xy) != s.inclusion())
        .then_some(Breach::Boundary)
}

/// Whether the horizontal position of `p` is allowed by the fence's shapes (targets of a
/// guided go-to are checked with it).
pub fn allows(fence: &FenceStore, p: [f32; 3]) -> bool {
    let xy = [p[0], p[1]];
    shapes(fence).all(|s| s.contains(xy) == s.inclusion())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::item::test_items::{at, command, stored_all};
    use crate::mission::validate::validate_plan;
    use crate::mission::PlanKind;
    use std::vec::Vec;

    const INC_V: MavCmd = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION;
    const EXC_V: MavCmd = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION;
    const INC_C: MavCmd = MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION;
    const EXC_C: MavCmd = MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION;

    fn vertex(cmd: MavCmd, n: usize, e: f32, north: f32) -> NavItem {
        NavItem {
            param1: n as f32,
            ..at(cmd, [e, north, 0.0])
        }
    }

    fn polygon(cmd: MavCmd, corners: &[[f32; 2]]) -> Vec<NavItem> {
        corners
            .iter()
            .map(|c| vertex(cmd, corners.len(), c[0], c[1]))
            .collect()
    }

    fn circle(cmd: MavCmd, e: f32, n: f32, r: f32) -> NavItem {
        NavItem {
            param1: r,
            ..at(cmd, [e, n, 0.0])
        }
    }

    fn store(items: &[NavItem]) -> FenceStore {
        let l = MissionLimits::DEFAULT;
        validate_plan(PlanKind::Fence, items.iter().copied(), &l).expect("a valid fence");
        let mut s = FenceStore::new();
        s.commit(stored_all(items), 0);
        s
    }

    /// A 20 m square around the origin with a 4 m exclusion circle at (5, 5).
    fn square_with_hole() -> FenceStore {
        let mut items = polygon(
            INC_V,
            &[[-10.0, 10.0], [10.0, 10.0], [10.0, -10.0], [-10.0, -10.0]],
        );
        items.push(circle(EXC_C, 5.0, 5.0, 4.0));
        store(&items)
    }

    const OFF: VerticalLimits = VerticalLimits {
        alt_max_m: None,
        depth_max_m: None,
    };

    #[test]
    fn test_square_with_hole_breach_where_expected() {
        let f = square_with_hole();
        assert_eq!(breach(&f, &OFF, [0.0, 0.0, 2.0]), None);
        assert_eq!(breach(&f, &OFF, [-9.0, 9.0, -3.0]), None);
        // Outside the inclusion square.
        assert_eq!(breach(&f, &OFF, [11.0, 0.0, 2.0]), Some(Breach::Boundary));
        assert_eq!(breach(&f, &OFF, [0.0, -10.5, 2.0]), Some(Breach::Boundary));
        // Inside the exclusion circle.
        assert_eq!(breach(&f, &OFF, [6.0, 6.0, 2.0]), Some(Breach::Boundary));
        assert!(allows(&f, [0.0, 0.0, 0.0]));
        assert!(!allows(&f, [6.0, 6.0, 0.0]));
    }

    #[test]
    fn test_vertical_limits_depth_then_altitude() {
        let empty = FenceStore::new();
        let lim = VerticalLimits {
            alt_max_m: Some(10.0),
            depth_max_m: Some(3.0),
        };
        assert_eq!(breach(&empty, &lim, [100.0, 0.0, 9.9]), None);
        assert_eq!(breach(&empty, &lim, [0.0, 0.0, -2.9]), None);
        assert_eq!(
            breach(&empty, &lim, [0.0, 0.0, 10.1]),
            Some(Breach::MaxAltitude)
        );
        assert_eq!(
            breach(&empty, &lim, [0.0, 0.0, -3.1]),
            Some(Breach::MaxDepth)
        );
        assert_eq!(breach(&empty, &OFF, [0.0, 0.0, -300.0]), None);
    }

    #[test]
    fn test_two_inclusions_must_both_hold() {
        // Two overlapping circles: only their lens is inside.
        let f = store(&[
            circle(INC_C, 0.0, 0.0, 10.0),
            circle(INC_C, 15.0, 0.0, 10.0),
        ]);
        assert_eq!(breach(&f, &OFF, [7.5, 0.0, 1.0]), None);
        assert_eq!(breach(&f, &OFF, [0.0, 0.0, 1.0]), Some(Breach::Boundary));
        // A concave (L-shaped) polygon and an exclusion polygon inside it.
        let mut items = polygon(
            INC_V,
            &[
                [0.0, 0.0],
                [20.0, 0.0],
                [20.0, 5.0],
                [5.0, 5.0],
                [5.0, 20.0],
                [0.0, 20.0],
            ],
        );
        items.extend(polygon(EXC_V, &[[1.0, 1.0], [3.0, 1.0], [2.0, 3.0]]));
        let f = store(&items);
        assert_eq!(breach(&f, &OFF, [15.0, 2.0, 1.0]), None);
        assert_eq!(breach(&f, &OFF, [2.0, 15.0, 1.0]), None);
        assert_eq!(breach(&f, &OFF, [15.0, 15.0, 1.0]), Some(Breach::Boundary));
        assert_eq!(breach(&f, &OFF, [2.0, 1.5, 1.0]), Some(Breach::Boundary));
    }

    #[test]
    fn test_items_refused_with_the_matching_result() {
        let l = MissionLimits::DEFAULT;
        let check = |item: NavItem| validate_item(&item, &l);
        use MavMissionResult as R;
        assert_eq!(check(vertex(INC_V, 3, 1.0, 1.0)), Ok(()));
        assert_eq!(
            check(vertex(INC_V, 2, 1.0, 1.0)),
            Err(R::MAV_MISSION_INVALID_PARAM1)
        );
        assert_eq!(
            check(vertex(INC_V, 1000, 1.0, 1.0)),
            Err(R::MAV_MISSION_INVALID_PARAM1)
        );
        assert_eq!(
            check(circle(INC_C, 0.0, 0.0, f32::NAN)),
            Err(R::MAV_MISSION_INVALID_PARAM1)
        );
        assert_eq!(
            check(circle(EXC_C, 0.0, 0.0, -1.0)),
            Err(R::MAV_MISSION_INVALID_PARAM1)
        );
        // Far away: the distance limit, as for mission items.
        assert_eq!(
            check(circle(INC_C, 5_000.0, 0.0, 10.0)),
            Err(R::MAV_MISSION_INVALID)
        );
        // No position, a return point, a mission command.
        assert_eq!(
            check(command(INC_C, 10.0, 0.0)),
            Err(R::MAV_MISSION_UNSUPPORTED_FRAME)
        );
        assert_eq!(
            check(at(MavCmd::MAV_CMD_NAV_FENCE_RETURN_POINT, [1.0, 1.0, 0.0])),
            Err(R::MAV_MISSION_UNSUPPORTED)
        );
        assert_eq!(
            check(at(MavCmd::MAV_CMD_NAV_WAYPOINT, [1.0, 1.0, 0.0])),
            Err(R::MAV_MISSION_UNSUPPORTED)
        );
    }

    #[test]
    fn test_zero_radius_circle_accepted_and_ignored() {
        // GIVEN MAVSDK's geofence example: a polygon plus a placeholder circle of radius 0
        let l = MissionLimits::DEFAULT;
        use MavMissionResult as R;
        for r in [0.0, -0.0] {
            assert_eq!(validate_item(&circle(INC_C, 0.0, 0.0, r), &l), Ok(()));
            assert_eq!(validate_item(&circle(EXC_C, 3.0, 3.0, r), &l), Ok(()));
        }
        for r in [f32::INFINITY, f32::NEG_INFINITY, -1e-30, f32::NAN] {
            assert_eq!(
                validate_item(&circle(INC_C, 0.0, 0.0, r), &l),
                Err(R::MAV_MISSION_INVALID_PARAM1),
                "{r}"
            );
        }
        let mut items = polygon(
            INC_V,
            &[[-10.0, 10.0], [10.0, 10.0], [10.0, -10.0], [-10.0, -10.0]],
        );
        items.push(circle(INC_C, 30.0, 30.0, 0.0));
        let f = store(&items);
        // THEN the circle is kept but no shape: only the square decides
        assert_eq!(f.items().len(), 5);
        assert_eq!(breach(&f, &OFF, [0.0, 0.0, 1.0]), None);
        assert!(allows(&f, [0.0, 0.0, 1.0]));
        assert_eq!(breach(&f, &OFF, [15.0, 0.0, 1.0]), Some(Breach::Boundary));
        // A fence of placeholders alone has nothing to enforce.
        let only = store(&[circle(INC_C, 0.0, 0.0, 0.0), circle(EXC_C, 0.0, 0.0, 0.0)]);
        assert!(!has_shapes(&only) && has_shapes(&f));
        assert_eq!(breach(&only, &OFF, [50.0, 50.0, 1.0]), None);
    }

    #[test]
    fn test_polygons_must_be_whole() {
        let l = MissionLimits::DEFAULT;
        let tri = polygon(INC_V, &[[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]]);
        // Short: two of three vertices, then a circle.
        let mut short = tri[..2].to_vec();
        short.push(circle(INC_C, 0.0, 0.0, 50.0));
        assert_eq!(
            validate_plan(PlanKind::Fence, short.iter().copied(), &l),
            Err(Refusal {
                seq: 2,
                result: MavMissionResult::MAV_MISSION_INVALID_PARAM1
            })
        );
        // Cut at the end.
        assert_eq!(
            validate_plan(PlanKind::Fence, tri[..2].iter().copied(), &l),
            Err(Refusal {
                seq: 1,
                result: MavMissionResult::MAV_MISSION_INVALID_PARAM1
            })
        );
        // Inclusion vertices continued as exclusion ones.
        let mut mixed = tri.clone();
        mixed[2].command = EXC_V;
        assert!(validate_plan(PlanKind::Fence, mixed.iter().copied(), &l).is_err());
        // Two whole polygons back to back.
        let mut two = tri.clone();
        two.extend(polygon(EXC_V, &[[1.0, 1.0], [2.0, 1.0], [1.0, 2.0]]));
        assert_eq!(
            validate_plan(PlanKind::Fence, two.iter().copied(), &l),
            Ok(())
        );
        // More items than the store holds.
        let many = std::vec![circle(INC_C, 0.0, 0.0, 9.0); FenceStore::CAPACITY + 1];
        assert_eq!(
            validate_plan(PlanKind::Fence, many.iter().copied(), &l),
            Err(Refusal {
                seq: 0,
                result: MavMissionResult::MAV_MISSION_NO_SPACE
            })
        );
    }

    #[test]
    fn test_no_fence_no_breach() {
        let f = FenceStore::new();
        assert_eq!(breach(&f, &OFF, [1e6, -1e6, 0.0]), None);
        assert!(allows(&f, [1e6, 0.0, 0.0]));
    }
}
