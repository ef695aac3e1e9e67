//! Where the arm's URDF comes from: a file a scenario names, or the SCORBOT-ER VII the binary
//! ships, so a scenario written in any folder runs without the project's `assets/`.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use super::error::UrdfError;
use super::model::ArmModel;

/// The text of `assets/scorbot_er7.urdf`, compiled into the binary.
const BUNDLED_TEXT: &str = include_str!("../../assets/scorbot_er7.urdf");

/// The URDF of the arm a run simulates.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum UrdfSource {
    /// The SCORBOT-ER VII of `assets/scorbot_er7.urdf`, as compiled into the binary.
    Bundled,
    /// A URDF file.
    File(PathBuf),
}

impl UrdfSource {
    /// How errors and reports name it: the file's path, or `scorbot_er7.urdf (built in)`.
    pub fn name(&self) -> String {
        match self {
            Self::Bundled => "scorbot_er7.urdf (built in)".to_owned(),
            Self::File(path) => path.display().to_string(),
        }
    }

    /// The URDF text; an unreadable file is an error naming it.
    pub fn read(&self) -> Result<Cow<'static, str>, UrdfError> {
        match self {
            Self::Bundled => Ok(Cow::Borrowed(BUNDLED_TEXT)),
            Self::File(path) => {
                std::fs::read_to_string(path)
                    .map(Cow::Owned)
                    .map_err(|e| UrdfError::Unreadable {
                        file: self.name(),
                        message: e.to_string(),
                    })
            }
        }
    }

    /// The folder mesh paths in the URDF are relative to (the bundled arm has no meshes).
    pub fn mesh_dir(&self) -> &Path {
        match self {
            Self::Bundled => Path::new("."),
            Self::File(path) => path.parent().unwrap_or(Path::new(".")),
        }
    }

    /// The URDF document, with its probe resized to `radius_m`: the `tool` link's one
    /// collision sphere, and every visual sphere of that link centred where it is. The
    /// simulation and the viewer then show the tool the scenario describes.
    pub fn robot_with_probe(&self, radius_m: f64) -> Result<urdf_rs::Robot, UrdfError> {
        let file = self.name();
        let mut robot =
            urdf_rs::read_from_string(&self.read()?).map_err(|e| UrdfError::InvalidXml {
                file: file.clone(),
                message: e
                    .to_string()
                    .split_whitespace()
                    .collect::<Vec<_>>()
                    .join(" "),
            })?;
        let probe_error = |message: String| UrdfError::Probe {
            file: file.clone(),
            message,
        };
        let tool = robot
            .links
            .iter_mut()
            .find(|l| l.name == "tool")
            .ok_or_else(|| probe_error("no such link".to_owned()))?;
        let centre = match tool.collision.as_mut_slice() {
            [collision] => match &mut collision.geometry {
                urdf_rs::Geometry::Sphere { radius } => {
                    *radius = radius_m;
                    collision.origin.xyz
                }
                other => {
                    return Err(probe_error(format!(
                        "its collision shape must be a sphere (the probe), not {other:?}"
                    )));
                }
            },
            shapes => {
                return Err(probe_error(format!(
                    "it must have exactly one collision shape (the probe sphere), it has {}",
                    shapes.len()
                )));
            }
        };
        for visual in tool.visual.iter_mut().filter(|v| v.origin.xyz == centre) {
            if let urdf_rs::Geometry::Sphere { radius } = &mut visual.geometry {
                *radius = radius_m;
            }
        }
        Ok(robot)
    }

    /// The arm model of this URDF.
    pub fn model(&self) -> Result<ArmModel, UrdfError> {
        ArmModel::from_urdf_str(&self.read()?, &self.name())
    }
}
