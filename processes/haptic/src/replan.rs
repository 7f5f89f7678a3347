//! `Replanner`: another route for the virtual operator when it is stuck, planned while it
//! holds still.
//!
//! It keeps the operator's map of the scene (the obstacles it knows, plus the spots it has
//! marked impassable) and the goals, and plans with [`crate::route::plan`]. A plan allocates
//! and takes from a few to tens of ms, so it never runs inside a realtime device cycle: in
//! realtime a helper thread plans and the operator polls for the answer each cycle; in
//! lockstep it is planned at once (the answer is ready at the next poll), so the session stays
//! deterministic.

use crate::route::{FormationModel, Route, RouteError, RouteParams, plan};
use acts_generator::obstacles::{Obstacle, ObstacleSet};
use nalgebra::Vector3;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;

/// What to plan: from where, through which goals, around which obstacles.
#[derive(Debug, Clone)]
struct Request {
    from: Vector3<f64>,
    goals: Vec<Vector3<f64>>,
    map: Vec<Obstacle>,
}

/// The helper thread and its two channels.
#[derive(Debug)]
struct Worker {
    requests: Option<Sender<Request>>,
    answers: Receiver<Result<Route, RouteError>>,
    thread: Option<JoinHandle<()>>,
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closing the request channel ends the thread's loop.
        self.requests.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Plans the operator's next route. See the module doc.
#[derive(Debug)]
pub struct Replanner {
    map: Vec<Obstacle>,
    goals: Vec<Vector3<f64>>,
    formation: FormationModel,
    params: RouteParams,
    worker: Option<Worker>,
    /// Inline mode: the answer of the last request, until polled.
    ready: Option<Result<Route, RouteError>>,
    learned: usize,
}

fn solve(
    r: &Request,
    formation: &FormationModel,
    params: &RouteParams,
) -> Result<Route, RouteError> {
    let set = ObstacleSet::new(&r.map).map_err(|e| RouteError::Map(e.to_string()))?;
    plan(&r.from, &r.goals, &set, formation, params)
}

impl Replanner {
    /// `map`: the obstacles the operator knows; `goals`: the payload positions it is to reach,
    /// in order. `background`: plan on a helper thread (realtime) instead of at once.
    pub fn new(
        map: Vec<Obstacle>,
        goals: Vec<Vector3<f64>>,
        formation: FormationModel,
        params: RouteParams,
        background: bool,
    ) -> std::io::Result<Self> {
        let worker = if background {
            let (tx, requests) = channel::<Request>();
            let (answers_tx, answers) = channel();
            let (f, p) = (formation.clone(), params.clone());
            let thread = std::thread::Builder::new()
                .name("acts-replan".into())
                .spawn(move || {
                    while let Ok(r) = requests.recv() {
                        if answers_tx.send(solve(&r, &f, &p)).is_err() {
                            break;
                        }
                    }
                })?;
            Some(Worker {
                requests: Some(tx),
                answers,
                thread: Some(thread),
            })
        } else {
            None
        };
        Ok(Self {
            map,
            goals,
            formation,
            params,
            worker,
            ready: None,
            learned: 0,
        })
    }

    /// Adds an obstacle it has learned of (a spot it got stuck at) to its map.
    pub fn learn(&mut self, o: Obstacle) {
        self.map.push(o);
        self.learned += 1;
    }

    /// How far (m) from the payload's centre the open formation reaches, with a UAV's
    /// radius, the planner's UAV margin and two grid cells: a spot this far away leaves the
    /// start of a new route free.
    pub fn clear_reach(&self) -> f64 {
        let f = &self.formation;
        (0..f.attachments.len())
            .map(|i| f.anchor(i, 0.0).xy().norm())
            .fold(0.0, f64::max)
            + f.uav_radius
            + self.params.uav_margin
            + 2.0 * self.params.cell
    }

    /// How many obstacles it has learned of.
    pub fn learned(&self) -> usize {
        self.learned
    }

    /// The obstacles it plans around.
    pub fn map(&self) -> &[Obstacle] {
        &self.map
    }

    /// Asks for a route from `from` through the goals from index `first_goal` on. The answer
    /// comes from [`Replanner::poll`].
    pub fn request(&mut self, from: Vector3<f64>, first_goal: usize) {
        let r = Request {
            from,
            goals: self.goals[first_goal.min(self.goals.len())..].to_vec(),
            map: self.map.clone(),
        };
        match self.worker.as_ref().and_then(|w| w.requests.as_ref()) {
            Some(tx) => {
                if tx.send(r.clone()).is_err() {
                    // The helper is gone (it cannot panic, but if it did): plan here.
                    self.worker = None;
                    self.ready = Some(solve(&r, &self.formation, &self.params));
                }
            }
            None => self.ready = Some(solve(&r, &self.formation, &self.params)),
        }
    }

    /// The answer to the last request, once it is there.
    pub fn poll(&mut self) -> Option<Result<Route, RouteError>> {
        if let Some(a) = self.ready.take() {
            return Some(a);
        }
        self.worker.as_ref().and_then(|w| w.answers.try_recv().ok())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall_with_a_door() -> Vec<Obstacle> {
        // A wall across x = 5 m with two 6 m gaps: y = -3..3 on the straight line, y = 6..12.
        let c = |y: f64, h: f64| Obstacle::Cuboid {
            center: Vector3::new(5.0, y, 4.0),
            half_extents: Vector3::new(0.5, h, 6.0),
            yaw: 0.0,
        };
        vec![c(-7.5, 4.5), c(4.5, 1.5), c(15.0, 3.0)]
    }

    fn door() -> Obstacle {
        Obstacle::Capsule {
            a: Vector3::new(5.0, 0.0, -20.0),
            b: Vector3::new(5.0, 0.0, 20.0),
            radius: 0.05,
        }
    }

    fn replanner(background: bool) -> Replanner {
        Replanner::new(
            wall_with_a_door(),
            vec![Vector3::new(10.0, 0.0, 4.0)],
            crate::route::test_formation(),
            RouteParams::default(),
            background,
        )
        .unwrap()
    }

    /// The way through the near gap, and once that spot is marked impassable, the way through
    /// the other gap: the same answer inline and from the helper thread.
    #[test]
    fn a_marked_spot_sends_the_route_through_the_other_gap() {
        for background in [false, true] {
            let mut r = replanner(background);
            let from = Vector3::new(0.0, 0.0, 4.0);
            r.request(from, 0);
            let first = loop {
                if let Some(a) = r.poll() {
                    break a.unwrap();
                }
                std::thread::yield_now();
            };
            assert!(first.waypoints.iter().all(|w| w.y.abs() < 1.0), "{first:?}");
            r.learn(door());
            assert_eq!((r.learned(), r.map().len()), (1, 4));
            r.request(from, 0);
            let second = loop {
                if let Some(a) = r.poll() {
                    break a.unwrap();
                }
                std::thread::yield_now();
            };
            let far = second.waypoints.iter().map(|w| w.y).fold(0.0, f64::max);
            assert!(far > 6.0 && far < 12.0, "{second:?}");
            assert_eq!(
                *second.waypoints.last().unwrap(),
                Vector3::new(10.0, 0.0, 4.0)
            );
            assert!(r.poll().is_none());
        }
    }

    #[test]
    fn goals_already_reached_are_left_out() {
        let mut r = Replanner::new(
            Vec::new(),
            vec![Vector3::new(3.0, 0.0, 4.0), Vector3::new(6.0, 0.0, 4.0)],
            crate::route::test_formation(),
            RouteParams::default(),
            false,
        )
        .unwrap();
        r.request(Vector3::new(3.0, 0.5, 4.0), 1);
        let route = r.poll().unwrap().unwrap();
        assert_eq!(route.waypoints, vec![Vector3::new(6.0, 0.0, 4.0)]);
    }
}
