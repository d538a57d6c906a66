//! Finding a graphics adapter before Bevy starts: Bevy's renderer panics when there is none, so
//! the viewer and the renderer ask wgpu first and return a typed error that says what to install.

/// The adapter wgpu would draw with.
#[derive(Clone, Debug)]
pub struct AdapterSummary {
    /// Its name, as the driver gives it (for example "llvmpipe (LLVM 19.1.7, 256 bits)").
    pub name: String,
    /// The graphics API it runs on.
    pub backend: String,
    /// Whether it is a software renderer on the CPU (Mesa's lavapipe, for example).
    pub software: bool,
}

/// No graphics adapter: nothing can be drawn, on screen or off.
#[derive(Clone, Debug, thiserror::Error)]
#[error(
    "no graphics adapter found ({reason}); install a Vulkan driver (on Debian or Ubuntu without a GPU, \
     the software one: `apt-get install mesa-vulkan-drivers libvulkan1`) and try again"
)]
pub struct NoAdapter {
    /// What wgpu said.
    pub reason: String,
}

/// The environment variable that hides every adapter from Wobble (set to anything but empty or
/// `0`): the viewer and the renderer then behave as on a machine without a graphics driver.
pub const HIDE_ADAPTERS_VARIABLE: &str = "WOBBLE_HIDE_ADAPTERS";

/// Asks wgpu for an adapter the way Bevy's renderer will (honouring `WGPU_BACKEND`), unless
/// [`HIDE_ADAPTERS_VARIABLE`] hides them.
pub fn find_adapter() -> Result<AdapterSummary, NoAdapter> {
    if std::env::var_os(HIDE_ADAPTERS_VARIABLE).is_some_and(|v| !v.is_empty() && v != "0") {
        return Err(NoAdapter {
            reason: format!("{HIDE_ADAPTERS_VARIABLE} hides them"),
        });
    }
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = bevy::tasks::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
        .map_err(|e| NoAdapter { reason: e.to_string() })?;
    let info = adapter.get_info();
    Ok(AdapterSummary {
        name: info.name,
        backend: format!("{:?}", info.backend),
        software: info.device_type == wgpu::DeviceType::Cpu,
    })
}

/// Whether any Vulkan driver is installed (an ICD manifest in the loader's standard folders):
/// what the rendering tests check before deciding to skip on a machine that has none.
pub fn vulkan_driver_installed() -> bool {
    ["/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d"]
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .any(|e| e.is_ok_and(|e| e.path().extension().is_some_and(|x| x == "json")))
}
