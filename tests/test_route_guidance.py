"""Proposition 1 in the loop (RouteGuidance) and the residual pursuit actor."""

import math
import types

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from quasinav.agent.networks import PursuitPrior, QuasimetricModel
from quasinav.agent.threads import torch_threads
from quasinav.evaluation.episode_metrics import route_cost_spearman
from quasinav.planning.route_field import RouteGuidance
from quasinav.quasimetrics import QuasimetricHead
from quasinav.terrain import make_scenario, plane_scenario


@pytest.fixture(scope="module")
def hill():
    return make_scenario("hill", seed=0)


@pytest.fixture(scope="module")
def flat():
    """Level grass: every edge's energy is its length times one constant (``segment_energy`` with dz = 0)."""
    return plane_scenario(soil="grass", kind="hill", size=64, goal_radius=1.0)


def _pose(xy, yaw=0.0):
    return TensorDict({"pose": torch.tensor([[*xy, 0.0, yaw]], dtype=torch.float32)}, [1])


def _plan(guide, goal):
    guide.plan(torch.tensor([0]), torch.tensor([goal], dtype=torch.float32))


def test_flat_route_points_at_the_goal_and_costs_its_distance(flat):
    guide = RouteGuidance([flat], "distance", lookahead=2.0)
    start, goal = (-5.0, -3.0), (5.0, 3.0)
    _plan(guide, goal)
    td = guide(_pose(start))
    to_goal = np.subtract(goal, start)
    bearing = math.atan2(td["route_vector"][0, 1], td["route_vector"][0, 0])
    assert abs(bearing - math.atan2(to_goal[1], to_goal[0])) < 0.25
    assert 0.9 < float(td["route_vector"].norm()) < 1.3  # about lookahead metres, over lookahead
    # the search starts from the nodes inside the goal circle, the start snaps to a node (each at most
    # step / sqrt(2) off the straight line), and a route over the 16 grid headings is at most
    # 1 / cos(atan(1/2) / 2) longer than the straight line
    straight, snap = np.linalg.norm(to_goal) - flat.goal_radius, guide.step / math.sqrt(2)
    assert straight - snap <= float(td["route_cost"]) <= (straight + 2 * snap) / math.cos(math.atan(0.5) / 2)
    assert float(guide(_pose(goal))["route_cost"]) == pytest.approx(0.0, abs=1e-6)


def test_route_vector_is_in_the_body_frame(flat):
    guide = RouteGuidance([flat], "distance")
    _plan(guide, (6.0, 0.0))
    ahead = guide(_pose((-6.0, 0.0), yaw=0.0))["route_vector"][0]
    left_turned = guide(_pose((-6.0, 0.0), yaw=math.pi / 2))["route_vector"][0]
    assert ahead[0] > 0.9 and abs(ahead[1]) < 0.1
    assert left_turned[1] < -0.9 and abs(left_turned[0]) < 0.1  # facing +y, the goal (+x) is on the right


def test_oracle_route_detours_around_the_hill_and_keeps_the_margin(hill):
    guide = RouteGuidance([hill], "oracle", margin_deg=5.0)
    _plan(guide, hill.goal)
    graph = guide.graphs[0]
    t = hill.terrain
    # walk the steering points from the start: every visited node is safe within the margin
    node = int(guide.node_of(torch.tensor(hill.start)))
    limit = math.radians(hill.safety.unsafe_slope_deg - 5.0)
    length, costs = 0.0, [float(guide.cost_to_go[0, node])]
    for _ in range(200):
        nxt = int(guide.node_of(guide.targets[0, node]))
        if nxt == node:
            break
        length += float(np.linalg.norm(graph.xy[nxt] - graph.xy[node]))
        node = nxt
        costs.append(float(guide.cost_to_go[0, node]))
        i, j = t.cell_of(*graph.xy[node])
        assert t.slope[i, j] <= limit + 1e-6
    assert np.linalg.norm(np.subtract(graph.xy[node], hill.goal)) < 1.0
    assert all(b <= a + 1e-9 for a, b in zip(costs, costs[1:]))  # cost-to-go falls along the route
    assert length > 1.02 * np.linalg.norm(np.subtract(hill.goal, hill.start))


def test_off_graph_positions_steer_back_to_the_graph_with_a_higher_cost(hill):
    guide = RouteGuidance([hill], "oracle", margin_deg=5.0)
    _plan(guide, hill.goal)
    t = hill.terrain
    steepest = np.unravel_index(np.argmax(t.slope), t.shape)
    assert t.slope[steepest] > math.radians(hill.safety.unsafe_slope_deg - 5.0)  # an off-graph cell
    xy = t.xy_of(*steepest)
    td = guide(_pose(xy))
    target = guide.targets[0, int(guide.node_of(torch.tensor(xy, dtype=torch.float32)))].numpy()
    assert 0 < np.linalg.norm(target - np.asarray(xy)) < 6.0  # the nearest node that reaches the goal
    assert torch.isfinite(td["route_cost"]).all() and torch.isfinite(td["route_vector"]).all()
    assert float(td["route_cost"]) > float(guide(_pose(hill.goal))["route_cost"])


class _FunctionHead(QuasimetricHead):
    """A head that computes ``fn(x, y)``; its ``edges`` is the base class's ``fn(z[src], z[dst])``."""

    def __init__(self, fn, dim: int):
        super().__init__(dim)
        self.fn = fn

    def _distance(self, x, y):
        return self.fn(x, y)


class _Quasimetric:
    """A stand-in for QuasimetricModel: ``head`` on ``embed_state`` of the nodes' qm_state."""

    inputs, frame = "position", "world"

    def __init__(self, head, embed_state=lambda states: states.double()):
        self.head, self.embedding = head, types.SimpleNamespace(embed_state=embed_state)


def test_learned_weights_are_scale_free_metres_and_a_length_quasimetric_routes_like_distance(flat):
    torch.manual_seed(0)
    model = QuasimetricModel("iqe", 16, 4, 32)
    weights = RouteGuidance([flat], "learned", model).edge_weights(0)
    lengths = RouteGuidance([flat], "distance").graphs[0].lengths
    assert weights.sum() == pytest.approx(lengths.sum())  # metres of average terrain
    assert not np.allclose(weights, lengths, rtol=0.05)  # the untrained d is not the edge length already
    scaled = _Quasimetric(_FunctionHead(lambda a, b: 37.5 * model.head(a, b), model.head.dim),
                          model.embedding.embed_state)
    np.testing.assert_allclose(RouteGuidance([flat], "learned", scaled).edge_weights(0), weights, rtol=1e-5)
    # d = 3 x the horizontal distance between the nodes: the routes of mode="distance"
    planar = _Quasimetric(_FunctionHead(lambda a, b: 3.0 * (a[..., :2] - b[..., :2]).norm(dim=-1), 3))
    guides = [RouteGuidance([flat], "learned", planar), RouteGuidance([flat], "distance")]
    for guide in guides:
        _plan(guide, (5.0, 3.0))
    learned, distance = guides
    torch.testing.assert_close(learned.cost_to_go, distance.cost_to_go, rtol=1e-5, atol=1e-5)
    # steering points agree but where equal-length routes tie; there both lie as far along the route
    cost_at = lambda targets: distance.cost_to_go[0, distance.node_of(targets[0])]  # noqa: E731
    assert (learned.targets == distance.targets).all(-1).float().mean() > 0.9
    assert (cost_at(learned.targets) - cost_at(distance.targets)).abs().max() <= distance.step * math.sqrt(5)


def test_a_goal_on_a_dropped_cell_is_still_reached_by_the_routes(hill):
    """A goal cell the tightened graph drops (no edge leads to it) must not cut the goal off."""
    guide = RouteGuidance([hill], "oracle", margin_deg=5.0)
    g = guide.graphs[0]
    t = hill.terrain
    limit = math.radians(hill.safety.unsafe_slope_deg - 5.0)
    steep = [n for n in np.flatnonzero(~g.entered) if limit < t.slope[t.cell_of(*g.xy[n])]
             and np.linalg.norm(g.xy[n]) < 15]
    goal = tuple(g.xy[steep[0]])
    _plan(guide, goal)
    assert guide.reached[0].mean() > 0.5  # most of the map routes to it
    start = torch.tensor(hill.start, dtype=torch.float32)
    node = int(guide.node_of(start))
    assert guide.reached[0, node]
    assert float(guide(_pose(hill.start))["route_cost"]) >= np.linalg.norm(np.subtract(goal, hill.start)) - 3.0


def test_batched_forward_matches_per_step_and_bad_use_raises(flat):
    guide = RouteGuidance([flat, flat], "distance")
    with pytest.raises(RuntimeError, match="plan"):
        guide(_pose((0.0, 0.0)))
    guide.plan(torch.tensor([0, 1]), torch.tensor([[5.0, 0.0], [-5.0, 2.0]]))
    poses = torch.randn(2, 7, 4) * 3
    batched = guide(TensorDict({"pose": poses}, [2, 7]))
    for t in range(7):
        step = guide(TensorDict({"pose": poses[:, t]}, [2]))
        torch.testing.assert_close(batched["route_vector"][:, t], step["route_vector"])
        torch.testing.assert_close(batched["route_cost"][:, t], step["route_cost"])
    with pytest.raises(ValueError, match="planned for 2 envs"):
        guide(_pose((0.0, 0.0)))


@pytest.mark.parametrize("kwargs, match", [
    (dict(mode="astar"), "route mode"), (dict(mode="learned"), "quasimetric"),
    (dict(mode="distance", lookahead=0.0), "lookahead"), (dict(mode="distance", margin_deg=30.0), "margin_deg"),
])
def test_bad_arguments_name_the_value(flat, kwargs, match):
    with pytest.raises(ValueError, match=match):
        RouteGuidance([flat], **kwargs)


def test_pursuit_prior_is_the_deterministic_action_of_an_untrained_residual():
    low, high = torch.tensor([-1.0, -2.0]), torch.tensor([1.0, 2.0])
    net = torch.nn.Linear(3, 4)
    torch.nn.init.zeros_(net.weight)
    torch.nn.init.zeros_(net.bias)
    prior = PursuitPrior(net, low, high)
    steer = torch.tensor([[1.0, 0.0], [1.0, 1.0], [-1.0, 0.0]])
    with torch.no_grad():
        loc, scale = prior(torch.zeros(3, 3), steer)
    action = low + (high - low) * (torch.tanh(loc) + 1) / 2
    torch.testing.assert_close(action[0], torch.tensor([0.8, 0.0]), atol=1e-5, rtol=0)
    assert action[1, 0] == pytest.approx(0.8 * math.cos(math.pi / 4), abs=1e-4)
    assert action[1, 1] == pytest.approx(2.0 * math.pi / 4, abs=1e-4)  # target on the left: turn left
    assert action[2, 0] == pytest.approx(0.0, abs=1e-5)  # target behind: turn on the spot
    assert (scale > 0).all()


def test_route_cost_spearman_ranks_against_the_energy_cost_to_go(flat, hill):
    # level ground of one soil: energy is proportional to length, so the shortest routes rank exactly like it
    flat_distance = RouteGuidance([flat], "distance")
    _plan(flat_distance, flat.goal)
    assert route_cost_spearman(flat_distance, flat) == pytest.approx(1.0, abs=1e-9)
    flat_distance.cost_to_go = -flat_distance.cost_to_go  # the reverse order
    assert route_cost_spearman(flat_distance, flat) == pytest.approx(-1.0, abs=1e-9)
    # on the hill the climb costs energy that plain distance ignores: far costs more, but not in the same order
    hill_distance = RouteGuidance([hill], "distance")
    _plan(hill_distance, hill.goal)
    assert 0.0 < route_cost_spearman(hill_distance, hill) < 0.999


def test_local_frame_edge_weights_are_the_models_distances_along_each_edge(hill):
    """Each edge weighed in its source's frame: the same as QuasimetricModel.distance(source, destination)."""
    torch.manual_seed(0)
    model = QuasimetricModel("iqe", 16, 4, 32, inputs="terrain", frame="local")
    guide = RouteGuidance([hill], "learned", model)
    g = guide.graphs[0]
    with torch.no_grad():
        direct = model.distance(g.states[g.src], g.states[g.dst]).double().numpy()
    direct = direct * (g.lengths.sum() / direct.sum())
    np.testing.assert_allclose(guide.edge_weights(0), direct, rtol=1e-5)


@pytest.mark.parametrize("frame", ["local", "world"])
def test_edge_weights_on_two_threads_are_those_of_one(hill, frame):
    """A run's routes do not depend on its ``threads`` setting."""
    torch.manual_seed(0)
    guide = RouteGuidance([hill], "learned", QuasimetricModel("iqe", 16, 4, 64, inputs="terrain", frame=frame))
    with torch_threads(1):
        one = guide.edge_weights(0)
    with torch_threads(2):
        two = guide.edge_weights(0)
    np.testing.assert_array_equal(two, one)


def test_interpolated_steering_moves_continuously_and_matches_the_nearest_node_on_a_node(hill):
    """Without interpolation the steering point jumps where the nearest node changes; the blend of the four
    surrounding nodes' points moves in steps no bigger than the robot's, and on a node it is that node's."""
    nearest, blended = (RouteGuidance([hill], mode="oracle", interpolate=flag) for flag in (False, True))
    for guide in (nearest, blended):
        _plan(guide, hill.goal)
    x0, y0 = nearest.origin[0] + 40 * nearest.step, nearest.origin[1] + 30 * nearest.step
    xs = x0 + torch.linspace(0.0, 3 * nearest.step, 61)

    def points(guide):
        pose = torch.stack([xs, torch.full_like(xs, y0), torch.zeros_like(xs), torch.zeros_like(xs)], -1)
        # body frame at yaw 0 is the world frame: the point is pose + lookahead * route_vector
        return pose[:, :2] + guide.lookahead * torch.stack([guide(_pose(p[:2].tolist()))["route_vector"][0]
                                                            for p in pose])

    step = float(xs[1] - xs[0])
    jumps_nearest = (points(nearest).diff(dim=0).norm(dim=-1)).max()
    jumps_blended = (points(blended).diff(dim=0).norm(dim=-1)).max()
    assert jumps_nearest > 5 * step and jumps_blended < 5 * step
    on_node = _pose([float(x0), float(y0)])
    torch.testing.assert_close(blended(on_node.clone())["route_vector"], nearest(on_node.clone())["route_vector"],
                               atol=1e-4, rtol=0)
    # off the nodes in both axes: the blend of the four corners' points with the bilinear weights
    fx, fy = 0.25, 0.7
    xy = torch.tensor([[x0 + fx * nearest.step, y0 + fy * nearest.step]])
    corner = lambda di, dj: nearest.targets[0, (40 + di) * nearest.grid[1] + 30 + dj]  # noqa: E731
    expected = ((1 - fx) * (1 - fy) * corner(0, 0) + (1 - fx) * fy * corner(0, 1) + fx * (1 - fy) * corner(1, 0)
                + fx * fy * corner(1, 1))
    torch.testing.assert_close(blended._blended_targets(torch.tensor([0]), xy)[0], expected, atol=1e-5, rtol=0)
    # past the map's corner: the corner node's point, as the nearest-node field gives
    outside = torch.tensor([[nearest.origin[0] + 1e3, nearest.origin[1] + 1e3]])
    last = nearest.targets[0, nearest.grid[0] * nearest.grid[1] - 1]
    torch.testing.assert_close(blended._blended_targets(torch.tensor([0]), outside)[0], last)


def test_the_pursuit_prior_turns_at_its_gain():
    low, high = torch.tensor([-1.0, -2.0]), torch.tensor([1.0, 2.0])
    steer = torch.tensor([[1.0, 0.3]])
    turns = [PursuitPrior(torch.nn.Identity(), low, high, turn_gain=gain).prior(steer)[0, 1] for gain in (1.0, 2.0)]
    assert turns[0] == pytest.approx(math.atan2(0.3, 1.0)) and turns[1] == pytest.approx(2 * float(turns[0]))


def _chain(xy):
    """A route through the points in order: node i's next node is i + 1, the last one ends it (scipy's -9999)."""
    return np.asarray(xy, float), np.r_[np.arange(1, len(xy)), -9999]


def _deviation(xy, start, end):
    """Largest distance of the route nodes strictly between ``start`` and ``end`` from the segment between them."""
    a, b = xy[start], xy[end]
    worst = 0.0
    for p in xy[start + 1:end]:
        t = np.clip(np.dot(p - a, b - a) / max(np.dot(b - a, b - a), 1e-12), 0.0, 1.0)
        worst = max(worst, float(np.linalg.norm(p - (a + t * (b - a)))))
    return worst


def test_straightening_moves_the_point_along_a_straight_stretch_and_stops_at_the_bend(flat):
    """An L-shaped route with 1 m between nodes: 2 m of look-ahead is two nodes on; straightened (0.3 m), the
    point runs along each leg up to 8 m or to the corner, and past the corner only when the start is on it."""
    xy, succ = _chain([(i, 0.0) for i in range(11)] + [(10.0, j) for j in range(1, 11)])
    plain = RouteGuidance([flat], "distance", lookahead=2.0)
    straight = RouteGuidance([flat], "distance", lookahead=2.0, straighten=0.3, reach=8.0)
    np.testing.assert_array_equal(plain._steering_nodes(xy, succ)[:12], np.arange(2, 14))
    np.testing.assert_array_equal(straight._steering_nodes(xy, succ)[:12], [8, 9, 10, 10, 10, 10, 10, 10, 10, 11,
                                                                             18, 19])
    assert straight._steering_nodes(xy, succ)[-1] == len(xy) - 1  # the route's end stays put


@pytest.mark.parametrize("tolerance", [0.1, 0.25, 0.6])
def test_straightened_points_are_the_farthest_within_the_tolerance_and_the_reach(flat, tolerance):
    """On random 16-connected routes: each node's straightened point lies on its route no nearer than the plain
    look-ahead point, every node passed lies within the tolerance of the line to it, and one node more would
    break the tolerance, the reach or the route's end (checked by brute force)."""
    rng = np.random.default_rng(0)
    moves = np.array([(1, 0), (1, 1), (0, 1), (2, 1), (1, 2), (-1, 1), (1, -1), (2, -1)], float) * 0.5
    xy, succ = _chain(np.cumsum(np.vstack([[0.0, 0.0], moves[rng.integers(0, len(moves), 80)]]), axis=0))
    lookahead, reach = 2.0, 6.0
    plain = RouteGuidance([flat], "distance", lookahead=lookahead)._steering_nodes(xy, succ)
    guide = RouteGuidance([flat], "distance", lookahead=lookahead, straighten=tolerance, reach=reach)
    ahead = guide._steering_nodes(xy, succ)
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=-1))]
    assert (ahead >= plain).all() and (ahead > plain).any()
    for i, (p, a) in enumerate(zip(plain, ahead)):
        if a > p:
            assert _deviation(xy, i, a) <= tolerance + 1e-9 and arc[a] - arc[i] <= reach + 1e-9
        if a < len(xy) - 1:  # the next node is refused
            assert _deviation(xy, i, a + 1) > tolerance - 1e-9 or arc[a + 1] - arc[i] > reach - 1e-9


def test_straightening_leaves_the_plain_field_unchanged_at_zero_and_rejects_bad_settings(hill):
    plain, zero = RouteGuidance([hill], "oracle"), RouteGuidance([hill], "oracle", straighten=0.0)
    for guide in (plain, zero):
        _plan(guide, hill.goal)
    torch.testing.assert_close(plain.targets, zero.targets, rtol=0, atol=0)
    with pytest.raises(ValueError, match="straighten must be >= 0 metres, got -0.5"):
        RouteGuidance([hill], "oracle", straighten=-0.5)
    with pytest.raises(ValueError, match=r"reach must be >= lookahead \(2.0 m\), got 1.0"):
        RouteGuidance([hill], "oracle", straighten=0.25, reach=1.0)
