//! HDM: every CAV drives exactly like a human driver (IDM + MOBIL + steering controller).

use weave_sim::driver::human_command;
use weave_sim::{Command, Controller, WorldView};

/// The human-driver-model controller, the 0 %-penetration baseline at any penetration.
#[derive(Clone, Debug, Default)]
pub struct Hdm;

impl Controller for Hdm {
    fn name(&self) -> &str {
        "hdm"
    }

    fn control(&mut self, view: &WorldView<'_>, cavs: &[usize], out: &mut [Command]) {
        for (o, &slot) in out.iter_mut().zip(cavs) {
            *o = human_command(view, slot);
        }
    }
}
