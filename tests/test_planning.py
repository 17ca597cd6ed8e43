"""Planning skills: the footprint C-space, RRT (OMPL) and BFS on every legacy maze, exploration goals
that spread out, and the construction site."""

import math
from pathlib import Path

import numpy as np
import pytest

from shelterbot.behaviours.skills.exploration_log import ExplorationLog
from shelterbot.behaviours.skills.planning import (
    CSpace,
    PlannerConfig,
    construction_site,
    deploy_stops,
    exploration_goal,
    free_cells,
    grid_optimal_length,
    plan,
)
from shelterbot.maps.grid import OccupancyGrid
from shelterbot.maps.io import load_map
from shelterbot.maps.model import ArenaMap, Bounds, Pose, Site

LEGACY = Path(__file__).resolve().parents[2] / "shared" / "reference" / "legacy-maps"
MAZES = sorted(LEGACY.glob("*")) if LEGACY.exists() else []
SIDE = 0.378


def far_goal(cspace: CSpace, start, rng) -> tuple[float, float, float]:
    """A goal the robot can reach and turn round at, as far from the start as the map allows (of 300
    samples): a goal in a corner may admit only one heading, which no planner can promise."""
    free, x0, y0 = free_cells(cspace, 0.02)
    cells = np.argwhere(free)
    best, best_d = None, -1.0
    for i, j in cells[rng.integers(0, len(cells), 300)]:
        goal = (x0 + (j + 0.5) * 0.02, y0 + (i + 0.5) * 0.02, 0.0)
        d = math.hypot(goal[0] - start[0], goal[1] - start[1])
        if d > best_d and cspace.grid.clearance(goal[0], goal[1]) >= cspace.outer:
            if not math.isfinite(grid_optimal_length(cspace, start, goal)):
                continue
            best, best_d = goal, d
    return best


def test_the_footprint_check_is_of_the_square_not_a_disc():
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=3))
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE, margin=0.0)
    # 0.22 m from the wall at x = 0: the square fits facing along the wall, not turned 45 degrees
    assert cspace.valid(0.22, 1.5, 0.0)
    assert not cspace.valid(0.22, 1.5, math.pi / 4)
    assert not cspace.valid(0.15, 1.5, 0.0)


def test_the_hopper_behind_the_base_is_part_of_the_footprint():
    """Backed up to 0.25 m from a wall the base alone fits, the hopper (to 0.27 m behind the centre)
    does not; facing the wall, the hopper points away and the pose is free."""
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=3))
    grid = OccupancyGrid.from_map(arena, include_hidden=False)
    base = CSpace(grid, SIDE, margin=0.0)
    with_hopper = CSpace(grid, SIDE, margin=0.0, tail=(-0.27, 0.057))
    assert base.valid(0.25, 1.5, 0.0)
    assert not with_hopper.valid(0.25, 1.5, 0.0)
    assert with_hopper.valid(0.25, 1.5, math.pi)
    assert with_hopper.without_margin().tail == (-0.27, 0.057)


def test_a_release_keeps_clear_of_the_tower_standing_at_the_site():
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=3))
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE, tail=(-0.27, 0.057))
    site, back = (1.5, 1.5), 0.235
    first = deploy_stops(cspace, site, back, 0.4)[0]
    assert math.hypot(first[0] - back * math.cos(first[2]) - 1.5, first[1] - back * math.sin(first[2]) - 1.5) < 1e-9
    stops = deploy_stops(cspace, site, back, 0.4, towers=[site])
    assert stops
    for x, y, h in stops:
        hopper = (x - back * math.cos(h), y - back * math.sin(h))
        assert math.hypot(hopper[0] - 1.5, hopper[1] - 1.5) >= 0.2 - 1e-9  # the new tower beside, not on it
        assert math.hypot(x - 1.5, y - 1.5) > cspace.outer  # turning there cannot swing the hopper into it


@pytest.mark.skipif(not MAZES, reason="no legacy maps beside the repository")
@pytest.mark.parametrize("path", MAZES, ids=lambda p: p.name)
@pytest.mark.parametrize("algorithm", ["rrt", "bfs"])
def test_planners_find_collision_free_paths_on_every_legacy_maze(path, algorithm):
    arena, _ = load_map(path)
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    start = (arena.start.x, arena.start.y, arena.start.theta)
    assert cspace.valid(*start)
    goal = far_goal(cspace, start, np.random.default_rng(0))
    result = plan(cspace, start, goal, PlannerConfig(algorithm=algorithm, fallback_bfs=False, time_budget_s=1.0))
    assert result.ok, result.reason
    assert result.planner == algorithm
    assert cspace.path_valid(result.path)
    assert math.hypot(result.path[-1][0] - goal[0], result.path[-1][1] - goal[1]) < 0.06
    assert result.length <= 1.5 * grid_optimal_length(cspace, start, goal)


def test_rrt_falls_back_to_bfs():
    arena, _ = load_map()
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    start = (arena.start.x, arena.start.y, arena.start.theta)
    goal = (arena.sites[0].x, arena.sites[0].y, 0.0)
    result = plan(cspace, start, goal, PlannerConfig(algorithm="rrt", time_budget_s=1e-6))
    assert result.ok and result.planner == "bfs"
    assert "rrt" in result.reason


@pytest.mark.parametrize("heading", [math.pi, -math.pi, 3 * math.pi])
def test_rrt_plans_from_a_pose_facing_exactly_west(heading):
    """math.remainder(pi, 2 pi) is pi, outside OMPL's [-pi, pi): RRT refused such a start ("the
    start pose collides at OMPL's check"), and a pose chosen at one of 16 headings is often one."""
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=3), obstacles=[])
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    config = PlannerConfig(algorithm="rrt", fallback_bfs=False)
    result = plan(cspace, (1.5, 1.5, heading), (0.6, 2.4, heading), config, seed=1)
    assert result.ok and result.planner == "rrt", result.reason


def test_planning_refuses_goals_inside_walls():
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=3), obstacles=[[(1, 1), (2, 1), (2, 2), (1, 2)]])
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    result = plan(cspace, (0.4, 0.4, 0.0), (1.5, 1.5, 0.0), PlannerConfig())
    assert not result.ok and "collides" in result.reason


def test_exploration_goals_spread_out():
    arena, _ = load_map()
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    rng = np.random.default_rng(0)
    goals: list = []
    for _ in range(6):
        g = exploration_goal(cspace, goals, (arena.start.x, arena.start.y), rng)
        assert g is not None and cspace.valid(*g)
        goals.append((g[0], g[1]))
    gaps = [min(math.dist(a, b) for b in goals if b is not a) for a in goals]
    assert min(gaps) > 0.8  # spread over the 4.6 x 3 m arena, not clustered


def test_an_exploration_goal_leaves_the_robot_room_to_turn_clear_of_a_remembered_block():
    """A goal whose turning circle takes in a block the robot remembers is not drawn: the drive-over
    robot, sent to a goal 0.21 m from a block by a wall, swept it with a corner of its base there."""
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=3), start=Pose(x=0.5, y=0.5))
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    block = (2.6, 2.6)  # where the farthest goal from the start would be
    near = []
    for seed in range(20):
        free = exploration_goal(cspace, [], (0.5, 0.5), np.random.default_rng(seed))
        near.append(math.dist(free[:2], block) < cspace.outer + 0.025)
        g = exploration_goal(
            cspace, [], (0.5, 0.5), np.random.default_rng(seed), keep_away=[block], keep_away_m=cspace.outer + 0.025
        )
        assert g is not None and math.dist(g[:2], block) >= cspace.outer + 0.025
    assert sum(near) >= 10  # without the block, most goals lie where it would be


def test_an_exploration_goal_cut_short_is_drawn_again_until_its_area_is_given_up():
    # A goal the robot never got to (a block sighting cut the drive short) is no reason to keep away
    # from its area: challenge_2015's corner pocket was never entered because its one goal counted.
    arena, _ = load_map()
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    here = (arena.start.x, arena.start.y)
    log = ExplorationLog()
    first = exploration_goal(cspace, log.explored(), here, np.random.default_rng(1))
    log.choose(first[:2])
    log.settle(here)  # the next choice is made from the start again: the first goal was not reached
    again = exploration_goal(cspace, log.explored(), here, np.random.default_rng(2))
    assert math.dist(first[:2], again[:2]) < 1.0  # the same far area, drawn again
    log.choose(again[:2])
    log.settle(again[:2])  # reached this time: the area counts as explored
    assert log.explored() == [again[:2]]
    after = exploration_goal(cspace, log.explored(), here, np.random.default_rng(3))
    assert math.dist(after[:2], again[:2]) > 1.5


def test_an_area_the_robot_never_gets_to_is_given_up_after_three_attempts():
    log = ExplorationLog()
    for g in [(2.0, 1.0), (2.2, 1.1), (1.9, 0.8)]:
        assert log.explored() == []
        log.choose(g)
        log.settle((0.0, 0.0))
    assert sorted(log.explored()) == sorted([(2.0, 1.0), (2.2, 1.1), (1.9, 0.8)])
    log.choose((-2.0, 1.0))  # one miss elsewhere does not close that area
    log.settle((0.0, 0.0))
    assert (-2.0, 1.0) not in log.explored()


def test_the_exploration_log_keeps_its_definition_over_thousands_of_goals():
    """A round that chooses a goal every tick (a mission that re-chooses while it recovers) logs
    thousands: the log still answers as its definition, a reached goal or an area missed `attempts` times."""
    import random

    rng = random.Random(7)
    log = ExplorationLog()
    for _ in range(2000):
        goal = (rng.uniform(0, 40), rng.uniform(0, 20))  # sparse enough that some areas stay open
        log.choose(goal)
        log.settle(goal if rng.random() < 0.2 else (-1.0, -1.0))
    missed = [g for g, hit in zip(log.goals, log.reached, strict=True) if not hit]
    given_up = [g for g in missed if sum(math.dist(g, o) <= log.area_m for o in missed) >= log.attempts]
    assert log.explored() == [g for g, hit in zip(log.goals, log.reached, strict=True) if hit] + given_up
    assert 0 < len(given_up) < len(missed)


def test_construction_site_is_the_maps_or_the_roomiest_point():
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=4, ymax=2), start=Pose(x=0.5, y=0.5), sites=[Site(x=3, y=1)])
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    assert construction_site(cspace, [(3.0, 1.0)]) == (3.0, 1.0)
    x, y = construction_site(cspace, [])
    assert abs(y - 1.0) < 0.05 and 0.9 < x < 3.1  # the middle of the room, as far from the walls as can be


def test_a_stop_is_clear_only_with_no_block_under_the_base_the_hopper_or_the_way_out():
    from shelterbot.behaviours.skills.planning import stop_clear_of

    stop = (1.0, 1.0, 0.0)  # facing +x; the hopper 0.235 m behind the centre
    half, back, out = 0.189, 0.235, 0.4
    assert stop_clear_of(stop, [], half, back, out)
    assert not stop_clear_of(stop, [(1.05, 0.9)], half, back, out)  # under the base
    assert not stop_clear_of(stop, [(0.75, 1.0)], half, back, out)  # under the hopper
    assert not stop_clear_of(stop, [(1.5, 1.1)], half, back, out)  # on the way out
    assert stop_clear_of(stop, [(1.0, 1.3), (0.4, 1.0), (1.8, 1.0)], half, back, out)  # beside, behind, beyond
    assert not stop_clear_of((1.0, 1.0, math.pi / 2), [(1.0, 1.5)], half, back, out)  # turned: ahead is +y


def test_a_plan_from_a_pose_pressed_against_a_tower_turns_away_from_it_not_through_it():
    """A robot that ended up against the square its map draws round a tower it released (the start
    collides): the plan's way out, a turn on the spot and a short drive, must not sweep the hopper
    through the tower (the nearest free pose did, 4.6 cm deep: a traced round lost a column)."""
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=3))
    tx, ty, r = 1.5, 1.5, 0.09  # as DeployTower draws a released tower in the robot's map
    square = [(tx - r, ty - r), (tx + r, ty - r), (tx + r, ty + r), (tx - r, ty + r)]
    cspace = CSpace(
        OccupancyGrid.from_map(arena, include_hidden=False).with_polygons([square]), SIDE, tail=(-0.27, 0.057)
    )
    start = (tx - 0.184, ty + 0.221, -2.031)  # the tower 0.29 m away, ahead and to the left
    outline = cspace.without_margin().outline

    def gap_to_the_tower(x, y, th):  # from the bare footprint to the tower as it stands (two 5 cm columns)
        px = x + math.cos(th) * outline[:, 0] - math.sin(th) * outline[:, 1]
        py = y + math.sin(th) * outline[:, 0] + math.cos(th) * outline[:, 1]
        return float(np.maximum(np.abs(px - tx), np.abs(py - ty)).min()) - 0.056

    assert not cspace.valid(*start) and gap_to_the_tower(*start) > 0
    for goal in [(0.6, 2.4, 0.0), (2.5, 2.5, 0.0), (0.5, 0.5, 0.0), (2.5, 0.5, 1.0)]:
        result = plan(cspace, start, goal, PlannerConfig(algorithm="rrt"), seed=1)
        assert result.ok, result.reason
        (x0, y0, th0), (x1, y1, _) = result.path[:2]
        course = math.atan2(y1 - y0, x1 - x0)
        turn = math.remainder(course - th0, 2 * math.pi)
        sweep = [(x0, y0, th0 + turn * t) for t in np.linspace(0, 1, 60)]
        sweep += [(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t, course) for t in np.linspace(0, 1, 20)]
        assert min(gap_to_the_tower(*pose) for pose in sweep) > 0, goal


@pytest.mark.skipif(not (LEGACY / "challenge_2012.txt").exists(), reason="no legacy maps beside the repository")
def test_a_grid_path_whose_first_shortcut_leads_nowhere_is_still_shortened():
    """From this start by a wall the farthest visible point is one where the robot cannot turn on
    (traced: the round drove the grid path's 151 waypoints, 2 cm apart, at a crawl, since the
    follower slows for each). A shorter first jump leaves a path of a few straight legs."""
    arena, _ = load_map(LEGACY / "challenge_2012.txt")
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE, tail=(-0.27, 0.057))
    start, goal = (0.5004, 0.3347, 2.1629), (-0.0196, 3.3347, 0.0)
    result = plan(cspace, start, goal, PlannerConfig(algorithm="bfs"))
    assert result.ok, result.reason
    assert cspace.path_valid(result.path)
    assert len(result.path) <= 12


def split_arena(door: float) -> ArenaMap:
    """A 3 x 3 m arena cut in two by a wall at x = 1.5, with a door `door` metres wide at y = 1.5 (0: none)."""
    low, high = 1.5 - door / 2, 1.5 + door / 2
    walls = [
        [(1.45, 0.0), (1.55, 0.0), (1.55, low), (1.45, low)],
        [(1.45, high), (1.55, high), (1.55, 3.0), (1.45, 3.0)],
    ]
    if door == 0:
        walls = [[(1.45, 0.0), (1.55, 0.0), (1.55, 3.0), (1.45, 3.0)]]
    return ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=3), obstacles=walls)


def bundled_pose_pairs(seed: int, n: int) -> tuple[CSpace, list[tuple[tuple, tuple]]]:
    """The bundled arena's C-space and `n` random (start, goal) pairs of free cell centres, facing east."""
    arena, _ = load_map()
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    free, x0, y0 = free_cells(cspace, 0.02)
    cells = np.argwhere(free)
    rng = np.random.default_rng(seed)
    picks = [cells[rng.integers(0, len(cells), 2)] for _ in range(n)]

    def pose(i: int, j: int) -> tuple[float, float, float]:
        return x0 + (j + 0.5) * 0.02, y0 + (i + 0.5) * 0.02, 0.0

    return cspace, [(pose(*a), pose(*b)) for a, b in picks]


def test_rrt_refuses_a_goal_walled_off_from_the_start_without_spending_its_budget(monkeypatch):
    """A plan no chain of free cells can make is refused at once; RRT given the plan anyway spends
    its whole budget and fails as well (its failed plans were most of a round's planning time)."""
    from shelterbot.behaviours.skills import planning

    cspace = CSpace(OccupancyGrid.from_map(split_arena(door=0.0), include_hidden=False), SIDE)
    config = PlannerConfig(algorithm="rrt", fallback_bfs=False, iterations=3000)
    refused = planning.plan_rrt(cspace, (0.6, 1.5, 0.0), (2.4, 1.5, 0.0), config, seed=1)
    assert not refused.ok and refused.reason == "no free cells join the start to the goal"
    monkeypatch.setattr(planning, "may_join", lambda *a, **k: True)
    tried = planning.plan_rrt(cspace, (0.6, 1.5, 0.0), (2.4, 1.5, 0.0), config, seed=1)
    assert not tried.ok and tried.reason == "no path within the time budget"


def count_rrt_iterations(monkeypatch) -> list[int]:
    """OMPL's termination checks from here on, one a planner iteration, counted in the list's one item."""
    from ompl import base as ob

    counted, real = [0], ob.PlannerTerminationCondition

    def counting(check):
        def step() -> bool:
            counted[0] += 1
            return check()

        return real(step)

    monkeypatch.setattr(ob, "PlannerTerminationCondition", counting)
    return counted


def test_rrt_stops_at_a_quarter_of_its_budget_once_the_grid_search_finds_no_way(monkeypatch):
    """A plan the free-cell check lets through but no path can make: RRT stops after
    `grid_check_after` iterations when BFS, asked then, finds no way, and BFS's answer is the
    fallback's, searched once (such plans were most of a round's planning time)."""
    from shelterbot.behaviours.skills import planning

    monkeypatch.setattr(planning, "may_join", lambda *a, **k: True)
    searches = []
    real_search = planning._bfs_where_it_can_reach
    monkeypatch.setattr(planning, "_bfs_where_it_can_reach", lambda *a: searches.append(a) or real_search(*a))
    iterations = count_rrt_iterations(monkeypatch)
    cspace = CSpace(OccupancyGrid.from_map(split_arena(door=0.0), include_hidden=False), SIDE)
    config = PlannerConfig(algorithm="rrt", iterations=4000, grid_check_after=1000)
    result = plan(cspace, (0.6, 1.5, 0.0), (2.4, 1.5, 0.0), config, seed=1)
    assert not result.ok
    assert result.reason == "rrt: no path found before BFS ruled one out; bfs: the goal is not reachable on the grid"
    assert iterations[0] == 1000 and len(searches) == 1
    iterations[0] = 0
    spent = plan(cspace, (0.6, 1.5, 0.0), (2.4, 1.5, 0.0), config.model_copy(update={"grid_check_after": 0}), seed=1)
    assert not spent.ok and "rrt: no path within the time budget" in spent.reason and iterations[0] > 4000


def test_a_plan_rrt_makes_through_a_door_is_not_stopped_by_the_grid_check(monkeypatch):
    """Through a door a few cm wider than the footprint, RRT's own path is kept, with or without the
    check: asked after one iteration, BFS finds the way, and RRT goes on as if never asked."""
    from shelterbot.behaviours.skills import planning

    searches = []
    real_search = planning._bfs_where_it_can_reach
    monkeypatch.setattr(planning, "_bfs_where_it_can_reach", lambda *a: searches.append(a) or real_search(*a))
    door = CSpace(OccupancyGrid.from_map(split_arena(door=SIDE + 0.1), include_hidden=False), SIDE, margin=0.0)
    paths, asked = [], []
    for check_after in (0, 1, 5000):
        config = PlannerConfig(algorithm="rrt", grid_check_after=check_after)
        result = plan(door, (0.6, 1.5, 0.0), (2.4, 1.5, 0.0), config, seed=2)
        assert result.ok and result.planner == "rrt", result.reason
        paths.append(result.path)
        asked.append(len(searches))
    assert paths[0] == paths[1] == paths[2] and asked == [0, 1, 1]  # BFS was asked in the second plan only


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_free_cell_check_never_refuses_a_plan_rrt_can_make(monkeypatch, seed):
    """Through a door a few cm wider than the footprint, and between random poses of the bundled
    arena: wherever RRT finds a path, the check lets it plan."""
    from shelterbot.behaviours.skills import planning
    from shelterbot.maps.joined import may_join

    monkeypatch.setattr(planning, "may_join", lambda *a, **k: True)
    config = PlannerConfig(algorithm="rrt", fallback_bfs=False)
    door = CSpace(OccupancyGrid.from_map(split_arena(door=SIDE + 0.1), include_hidden=False), SIDE, margin=0.0)
    through = planning.plan_rrt(door, (0.6, 1.5, 0.0), (2.4, 1.5, 0.0), config, seed=seed)
    assert through.ok and may_join(door, (0.6, 1.5), (2.4, 1.5), config.goal_tolerance_m, config.check_step_m)
    cspace, pairs = bundled_pose_pairs(seed, 12)
    made = 0
    for start, goal in pairs:
        if planning.plan_rrt(cspace, start, goal, config, seed=seed).ok:
            made += 1
            assert may_join(cspace, start[:2], goal[:2], config.goal_tolerance_m, config.check_step_m)
    assert made >= 6


def test_release_stops_are_the_same_when_asked_again_from_another_approach():
    """The free stops are kept per C-space; asked again, from any approach, the answer is what a new
    C-space gives."""
    arena, _ = load_map()
    grid = OccupancyGrid.from_map(arena, include_hidden=False)
    site = (arena.sites[0].x, arena.sites[0].y)
    kept = CSpace(grid, SIDE, tail=(-0.27, 0.08))
    for approach in (0.0, 2.0, -1.2, 0.0):
        fresh = CSpace(grid, SIDE, tail=(-0.27, 0.08))
        expected = deploy_stops(fresh, site, 0.2, 0.4, approach, 0.45, [(site[0] + 0.3, site[1])])
        assert deploy_stops(kept, site, 0.2, 0.4, approach, 0.45, [(site[0] + 0.3, site[1])]) == expected
        assert expected


@pytest.mark.parametrize("seed", [1, 2])
def test_bfs_is_answered_at_once_only_where_it_would_fail(seed):
    """BFS asked for a goal walled off gives the answer BFS itself gives; between random poses of the
    bundled arena and through a door, wherever BFS finds a path the free-cell check lets it search."""
    from shelterbot.behaviours.skills import planning
    from shelterbot.maps.joined import may_join

    config = PlannerConfig(algorithm="bfs")
    hop = 2.2 * config.bfs_resolution_m
    walled = CSpace(OccupancyGrid.from_map(split_arena(door=0.0), include_hidden=False), SIDE)
    start, goal = (0.6, 1.5, 0.0), (2.4, 1.5, 0.0)
    assert plan(walled, start, goal, config).reason == planning.plan_bfs(walled, start, goal, config).reason
    door = CSpace(OccupancyGrid.from_map(split_arena(door=SIDE + 0.1), include_hidden=False), SIDE, margin=0.0)
    assert plan(door, start, goal, config).ok
    cspace, pairs = bundled_pose_pairs(seed, 20)
    found = 0
    for a, b in pairs:
        if planning.plan_bfs(cspace, a, b, config).ok:
            found += 1
            assert may_join(cspace, a[:2], b[:2], max(config.goal_tolerance_m, hop), hop)
    assert found >= 10


def test_after_the_warm_up_a_round_compiles_no_kernel_of_the_robots_skills():
    """A kernel compiled during a tick holds the interpreter for seconds: on a board, the readings go
    stale and the run faults (seen twice in fresh-clone CI, at 1.5 s: the planners, then the range
    model). After the warm-up, 60 s of the primary mission in the sim (a depth camera, sonars)
    compiles nothing more outside the sim's own geometry (maps.segments)."""
    from kernel_census import compiled_in_a_round

    setup = (
        "from shelterbot.maps.io import load_map\n"
        "from shelterbot.hal.profiles import load_profile\n"
        "from shelterbot.tools.warm_up import warm_up\n"
        "warm_up(load_map()[0].prior(), load_profile('rss2015'))"
    )
    robot_side, sim_geometry = ("shelterbot.behaviours", "shelterbot.maps"), ("shelterbot.maps.segments",)
    assert compiled_in_a_round(setup, robot_side, sim_geometry, duration=60) == []


def test_the_motion_checker_gives_the_kernels_own_answers():
    """OMPL asks the motion checker hundreds of thousands of times a round; it calls the compiled
    kernel without numba's dispatcher, and must answer as the dispatcher does."""
    from ompl import base as ob

    from shelterbot.maps import cspace as cspace_module

    arena, _ = load_map()
    space = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    check = space.motion_checker()
    g = space.grid
    args = (g.distance, g.occupied, g.x0, g.y0, 1.0 / g.resolution, space._ox, space._oy, space.inner, space.outer)
    se2 = ob.SE2StateSpace()
    a, b = se2.allocState(), se2.allocState()
    rng = np.random.default_rng(7)
    answers = []
    for _ in range(400):
        pa, pb = rng.uniform([0.2, 0.2, -3.1], [4.0, 2.8, 3.1], (2, 3))
        for state, pose in ((a, pa), (b, pb)):
            state.setX(float(pose[0]))
            state.setY(float(pose[1]))
            state.setYaw(float(pose[2]))
        nd = int(rng.integers(1, 40))
        expected = cspace_module._se2_motion_valid(*args, *map(float, pa), *map(float, pb), nd)
        assert check(a, b, nd) == expected
        answers.append(expected)
    assert 0 < sum(answers) < len(answers)  # both answers were asked for
