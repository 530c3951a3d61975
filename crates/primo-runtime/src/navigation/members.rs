//! Characters joining and leaving a crowd under navigation ([`Navigation::sync`]).

use super::{AgentState, Navigation, coupling_groups};
use crate::avoidance::Grid;
use crate::crowd::{CharacterId, Crowd, NewCharacter};
use crate::error::RuntimeError;
use crate::navigation::AgentPlan;

/// Add every character of `all` to `crowd` and bring its navigation (if any) up to date
/// once, all or none: the one place the C API and Python add characters through. On a
/// refusal (by the crowd, or by the navigation: a newcomer too close to someone) the crowd
/// and the navigation are as they were, and the error comes with the index in `all` of the
/// character refused.
pub fn add_characters(
    crowd: &mut Crowd,
    mut nav: Option<&mut Navigation>,
    all: &[NewCharacter],
) -> Result<Vec<CharacterId>, (usize, RuntimeError)> {
    let mut ids = Vec::with_capacity(all.len());
    let mut failure = None;
    for (k, n) in all.iter().enumerate() {
        match crowd.add_character(n) {
            Ok(id) => ids.push(id),
            Err(e) => {
                failure = Some((k, e));
                break;
            }
        }
    }
    if failure.is_none()
        && let Some(nav) = nav.as_deref_mut()
        && let Err(e) = nav.sync(crowd)
    {
        let k = match &e {
            RuntimeError::Character { index, .. } => crowd
                .ids()
                .get(*index)
                .and_then(|id| ids.iter().position(|j| j == id))
                .unwrap_or(0),
            _ => 0,
        };
        failure = Some((k, e));
    }
    if let Some((k, e)) = failure {
        let undo = ids
            .iter()
            .rev()
            .try_for_each(|id| crowd.remove_character(*id))
            .and_then(|()| nav.map_or(Ok(()), |nav| nav.sync(crowd)));
        return Err((k, undo.err().unwrap_or(e)));
    }
    Ok(ids)
}

impl Navigation {
    /// The handles of the characters it steers, in index order.
    pub fn ids(&self) -> &[CharacterId] {
        &self.ids
    }

    /// Catch up with characters that joined or left `crowd` since the last call (by their
    /// handles, [`Crowd::add_character`], [`Crowd::remove_character`]): a leaving character's
    /// plan and state go with it, and whoever followed it walks on (no plan); a joining one
    /// walks on until it is given waypoints ([`Navigation::set_waypoints`]). The others keep
    /// their plans and where they are on them. Call it after adding or removing characters
    /// and before the next step: until then the navigation leaves the inputs alone. Errors
    /// as [`Navigation::new`] for a joining character whose model cannot walk, or who starts
    /// closer than two radii to someone.
    pub fn sync(&mut self, crowd: &Crowd) -> Result<(), RuntimeError> {
        if self.ids == crowd.ids() {
            return Ok(());
        }
        for j in (0..self.ids.len()).rev() {
            if crowd.index_of(self.ids[j]).is_none() {
                self.remove_at(j);
            }
        }
        let mut joined = Vec::new();
        for (i, &id) in crowd.ids().iter().enumerate() {
            if self.ids.get(i) != Some(&id) {
                self.insert_at(crowd, i, id)?;
                joined.push(i);
            }
        }
        let (group, pace_setter) = coupling_groups(crowd.network());
        self.group_pace = vec![1.0; pace_setter.len()];
        self.group = group;
        self.pace_setter = pace_setter;
        let n = self.ids.len();
        if n > self.grid.capacity() {
            // Room to grow: joins one at a time do not rebuild it each time.
            self.grid = Grid::new(n + n / 4, self.neighbour_distance);
        }
        // A newcomer must stand clear of everyone (the others' roots as they are now; the
        // next frame gathers positions and velocities as usual).
        let two_r = 2.0 * self.params.radius;
        for &i in &joined {
            let p = crowd.locomotion(i).root_xz;
            let clash = (0..n).filter(|&j| j != i).find_map(|j| {
                let q = crowd.locomotion(j).root_xz;
                let d = (p[0] - q[0]).hypot(p[1] - q[1]);
                (d < two_r).then_some((j, d))
            });
            if let Some((j, d)) = clash {
                return Err(super::character(
                    i,
                    "start",
                    format!(
                        "joins {d:.4} units from character {j}, closer than two radii ({two_r:.4})"
                    ),
                ));
            }
        }
        Ok(())
    }

    fn remove_at(&mut self, j: usize) {
        self.ids.remove(j);
        self.plans.remove(j);
        for p in &mut self.plans {
            if let Some(f) = p.follow.as_mut() {
                if f.leader == j {
                    p.follow = None;
                } else if f.leader > j {
                    f.leader -= 1;
                }
            }
        }
        self.agents.remove(j);
        self.state.remove(j);
        self.positions.remove(j);
        self.velocities.remove(j);
        self.headings.remove(j);
        self.forwards.remove(j);
        self.speeds.remove(j);
        self.paces.remove(j);
        self.ramps.remove(j);
        self.resting.remove(j);
        self.body_radii.remove(j);
        self.cadences.remove(j);
        self.trail_of.remove(j);
        self.roots.remove(j);
        self.pulled.remove(j);
        self.last_phases.remove(j);
    }

    /// Character `i` of `crowd` joins at `i` (the ones before it are the crowd's too).
    fn insert_at(&mut self, crowd: &Crowd, i: usize, id: CharacterId) -> Result<(), RuntimeError> {
        let plan = AgentPlan::default();
        let agent = Navigation::agent(crowd, &self.params, &plan, crowd.len(), i)?;
        self.ids.insert(i, id);
        for p in &mut self.plans {
            if let Some(f) = p.follow.as_mut()
                && f.leader >= i
            {
                f.leader += 1;
            }
        }
        self.plans.insert(i, plan);
        self.body_radii.insert(i, agent.radius);
        self.agents.insert(i, agent);
        self.state.insert(i, AgentState::start());
        self.positions.insert(i, [0.0; 2]);
        self.velocities.insert(i, [0.0; 2]);
        self.headings.insert(i, 0.0);
        self.forwards.insert(i, [0.0, 1.0]);
        self.speeds.insert(i, 0.0);
        self.paces.insert(i, 0.0);
        self.ramps.insert(i, 1.0);
        self.resting.insert(i, false);
        self.cadences.insert(i, 1.0);
        self.trail_of.insert(i, None);
        self.roots.insert(i, [0.0; 2]);
        self.pulled.insert(i, false);
        self.last_phases.insert(i, f64::NAN);
        Ok(())
    }
}
