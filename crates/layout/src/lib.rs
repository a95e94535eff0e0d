//! Kitchen layouts and scenario files, and the rules of movement, reach and
//! inventory that both the synthesis crate and the kitchen crate use.
//!
//! A scenario file (TOML) describes either a kitchen map, from which the
//! robot MDP and the human's grid model are generated, or an explicit robot
//! MDP. [`parse_scenario`] validates it and reports errors with a byte span
//! that [`ScenarioError::render`] turns into `FILE:LINE:COL` and a caret.
//!
//! ```
//! use layout::{parse_scenario, Actor, HumanInput, Dir, Pose, Pos, Target, TrayId};
//!
//! let src = r##"
//! id = "tiny"
//! formula = "F salt_r"
//! [kitchen]
//! map = [
//!   "hH#",
//!   "...",
//!   "#S#",
//!   "...",
//!   "rR#",
//! ]
//! trays = [{ symbol = "S", ingredient = "salt" }]
//! "##;
//! let scenario = parse_scenario(src).unwrap();
//! let kitchen = scenario.layout().unwrap();
//! // The human stands above the tray row; pressing down reaches into the tray.
//! let (pose, _) = kitchen.human_step(Pose::at(Pos::new(1, 3)), HumanInput::Key(Dir::Down)).unwrap();
//! assert_eq!(pose.reach, Some(Target::Tray(TrayId(0))));
//! // The reach lasts one step: with no key the human withdraws.
//! let (pose, _) = kitchen.human_step(pose, HumanInput::None).unwrap();
//! assert_eq!(pose.reach, None);
//! assert_eq!(kitchen.propositions(Actor::Robot), ["salt_r", "delivery_r"]);
//! ```

pub mod family;
mod grid;
mod humans;
pub mod keys;
mod kitchen_map;
mod scenario;
mod source;

pub use family::{KitchenFamily, generated_kitchen};
pub use grid::{
    Actor, Cell, Dir, Exchange, HumanId, HumanInput, HumanMove, Inventories, Inventory, Layout, Pos, Pose, RobotAction,
    Side, Target, Tray, TrayId,
};
pub use humans::{HumansExchange, Stepped};
pub use kitchen_map::{GridModel, MAX_KITCHEN_HUMANS};
pub use scenario::{ExplicitMdp, ExplicitState, RobotModel, Scenario, parse_scenario};
pub use source::{ScenarioError, line_column};
