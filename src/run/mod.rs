//! Runs: what defines one (its [`RunPlan`]), the loop that drives it through its sample and
//! snapshot times with checkpoints and a stop request ([`drive`]), resuming from a checkpoint,
//! the hand-over of a system run elsewhere as a resumable run, ensembles of independent runs,
//! and the presets and set-up that systems come from. The command line and the explorer both
//! run systems through this layer.

pub mod checkpoint;
pub mod drive;
pub mod ensemble;
pub mod plan;
pub mod preset;
pub mod snapshots;
pub mod system;

pub use checkpoint::{Handover, decode_checkpoint, read_checkpoint, write_resumable};
pub use drive::{INTERRUPTED, Interrupted, RunOptions, Watch, request_stop, resume, run_plan_with};
pub use ensemble::{Existing, MemberWatch, member_plan, run_dir, run_ensemble};
pub use plan::{RunPlan, Summary, prepare_out_dir};
