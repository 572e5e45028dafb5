//! SIGINT/SIGTERM as the runs see them: [`protocol::interrupt`]'s flag, which a fluid-only
//! run installs itself and a coupled run's iceoryx2 end installs in front of iceoryx2's
//! handler (so that a Ctrl-C is never lost to iceoryx2's own, clearable slot).

pub use protocol::interrupt::{install, requested};
