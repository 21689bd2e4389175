use super::*;

fn grid() -> OccupancyGrid<f32> {
    OccupancyGrid::new(GridGeometry::default(), 0.0)
}

#[test]
fn geometry_rejects_bad_resolution_and_origin() {
    assert!(GridGeometry::with_resolution(0.0).is_err());
    assert!(GridGeometry::with_resolution(f64::NAN).is_err());
    assert!(GridGeometry::with_resolution(-5.0).is_err());
    assert!(GridGeometry::new(50.0, Point2::new(f64::INFINITY, 0.0)).is_err());
}

#[test]
fn floor_and_ceil_indices() {
    for v in [-3.5, -3.0, -0.2, 0.0, 0.2, 2.0, 2.7, 1e6 + 0.5] {
        assert_eq!(floor_index(v), Some(v.floor() as i32), "{v}");
        assert_eq!(ceil_index(v), Some(v.ceil() as i32), "{v}");
    }
    assert_eq!(floor_index(f64::NAN), None);
    assert_eq!(ceil_index(2e9), None);
}

#[test]
fn world_cell_round_trip_including_negative_coordinates() {
    let g = GridGeometry::new(50.0, Point2::new(-10.0, 20.0)).unwrap();
    assert_eq!(
        g.world_to_cell(Point2::new(-10.0, 20.0)),
        Some(CellIndex::new(0, 0))
    );
    assert_eq!(
        g.world_to_cell(Point2::new(-10.1, 19.9)),
        Some(CellIndex::new(-1, -1))
    );
    assert_eq!(
        g.world_to_cell(Point2::new(-1000.0, -1000.0)),
        Some(CellIndex::new(-20, -21))
    );
    for c in [
        CellIndex::new(-7, 3),
        CellIndex::new(0, -1),
        CellIndex::new(123, -456),
    ] {
        assert_eq!(g.world_to_cell(g.cell_center(c)), Some(c));
    }
    assert_eq!(g.world_to_cell(Point2::new(f64::NAN, 0.0)), None);
    assert_eq!(g.world_to_cell(Point2::new(1e300, 0.0)), None);
}

#[test]
fn lookups_are_options_and_the_grid_grows_in_every_direction() {
    let mut g = grid();
    assert_eq!(g.get(CellIndex::new(0, 0)), None);
    assert_eq!(g.known_bounds(), None);
    assert!(g.set(CellIndex::new(-100, -3), 1.0));
    assert!(g.set(CellIndex::new(5000, 70), -2.0));
    assert_eq!(g.get(CellIndex::new(-100, -3)), Some(&1.0));
    assert_eq!(g.known(CellIndex::new(5000, 70)), Some(-2.0));
    // Same tile as (-100, -3) but never written: allocated, yet unknown.
    assert_eq!(g.get(CellIndex::new(-99, -3)), Some(&0.0));
    assert_eq!(g.known(CellIndex::new(-99, -3)), None);
    assert_eq!(g.get(CellIndex::new(10_000, 10_000)), None);
    assert!(g.get_mut(CellIndex::new(10_000, 10_000)).is_none());
    assert_eq!(g.tile_count(), 2);
    assert_eq!(
        g.known_bounds(),
        Some(CellRect {
            min: CellIndex::new(-100, -3),
            max: CellIndex::new(5000, 70)
        })
    );
    assert!(!g.set(CellIndex::new(i32::MAX, 0), 1.0));
}

#[test]
fn update_row_crosses_tiles_and_known_cells_is_deterministic() {
    let mut g = grid();
    let mut seen = Vec::new();
    g.update_row(-1, -40, 40, |x0, chunk| {
        seen.push((x0, chunk.len()));
        for v in chunk.iter_mut() {
            *v += 1.0;
        }
    });
    assert_eq!(seen, vec![(-40, 40), (0, 41)]);
    let cells: Vec<_> = g.known_cells().collect();
    assert_eq!(cells.len(), 81);
    assert!(cells.iter().all(|(c, v)| c.y == -1 && *v == 1.0));
    let mut xs: Vec<i32> = cells.iter().map(|(c, _)| c.x).collect();
    xs.sort_unstable();
    assert_eq!(xs, (-40..=40).collect::<Vec<_>>());
    let again: Vec<_> = g.known_cells().collect();
    assert_eq!(cells, again);
}

#[test]
fn padded_rows_cover_exactly_the_asked_cells_as_active() {
    let mut g = grid();
    let mut seen = Vec::new();
    // Row 15 is the top row of its tiles: padding after column 63 would leave the tile,
    // so the second tile's piece is padded before.
    for (x0, x1) in [(-3, 5), (60, 63), (-40, 40)] {
        g.update_row_padded(15, x0, x1, 4, |first, chunk, active| {
            assert_eq!(chunk.len() % 4, 0);
            seen.push((first, chunk.len(), active.clone()));
            for v in &mut chunk[active] {
                *v += 1.0;
            }
        });
    }
    assert_eq!(
        seen,
        vec![
            (-4, 4, 1..4),
            (0, 8, 0..6),
            (60, 4, 0..4),
            (-40, 40, 0..40),
            (0, 44, 0..41)
        ]
    );
    let cells: Vec<_> = g.known_cells().collect();
    assert!(cells.iter().all(|(c, _)| c.y == 15));
    assert_eq!(cells.len(), 85);
    assert_eq!(g.known(CellIndex::new(3, 15)), Some(2.0));
    assert_eq!(g.known(CellIndex::new(62, 15)), Some(1.0));
}

#[test]
fn update_line_visits_a_digital_line_from_end_to_end() {
    let mut g = grid();
    let (a, b) = (CellIndex::new(-70, 5), CellIndex::new(45, -33));
    let mut n = 0;
    g.update_line(a, b, |v, last| {
        n += 1;
        *v = if last { 2.0 } else { 1.0 };
    });
    // 8-connected: one cell per step of the longer axis.
    assert_eq!(n, 116);
    assert_eq!(g.known(b), Some(2.0));
    assert_eq!(g.known(a), Some(1.0));
    let cells: Vec<_> = g.known_cells().collect();
    assert_eq!(cells.len(), 116);
    // Every cell is within half a cell of the ideal line (Bresenham's guarantee).
    for (c, _) in cells {
        let t = f64::from(c.x - a.x) / 115.0;
        let y = f64::from(a.y) + t * f64::from(b.y - a.y);
        assert!((f64::from(c.y) - y).abs() <= 0.5 + 1e-9, "{c:?}");
    }
    let mut one = 0;
    g.update_line(a, a, |_, last| {
        assert!(last);
        one += 1;
    });
    assert_eq!(one, 1);
    g.update_line(a, CellIndex::new(i32::MAX, 0), |_, _| {
        panic!("out of range")
    });
}

#[test]
fn memory_of_200m_square() {
    // 200 m x 200 m at 50 mm = 4000 x 4000 cells, every one written. Deliberately not
    // aligned to tiles so the ragged edges cost what they would in the field.
    let g = GridGeometry::default();
    let mut grid: OccupancyGrid<f32> = OccupancyGrid::new(g, 0.0);
    let x0 = -1999;
    for y in -2017..(-2017 + 4000) {
        grid.update_row(y, x0, x0 + 3999, |_, chunk| chunk.fill(0.5));
    }
    let bounds = grid.known_bounds().unwrap();
    assert_eq!(bounds.width() * bounds.height(), 16_000_000);
    let bytes = grid.memory_bytes();
    assert!(bytes <= 64 * 1024 * 1024, "{bytes} bytes for 16 M cells");
    // And the overhead over the raw 4 bytes/cell is small.
    assert!(bytes < 16_000_000 * 4 * 105 / 100, "{bytes}");
}
