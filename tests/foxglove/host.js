// Renders Foxglove Studio's App from the prebuilt bundle with an in-memory layout storage that
// holds one layout (fetched from /layout.json, the file given to check.mjs) and selects it, an
// in-memory app configuration, and the remote-file and Foxglove WebSocket data sources (opened
// by the page's own URL, `?ds=remote-file&ds.url=...` or `?ds=foxglove-websocket&ds.url=ws://...`,
// the same deep links Foxglove's web app takes).
/* global React, ReactDOM */
"use strict";
(function () {
  const LAYOUT_ID = "ghv-flight";
  const ghv = (window.__ghv = { errors: [], ready: false });

  // Settings a first-time user would otherwise be asked about, or that would cover panels.
  const CONFIG_DEFAULTS = {
    colorScheme: "light",
    timezone: "UTC",
    "telemetry.telemetryEnabled": false,
    "telemetry.crashReportingEnabled": false,
    enableNewTopNav: false,
    launchPreference: "web",
    "ui.open-dialog-startup": false,
    hideSignInPrompt: true,
    "updates.enabled": false,
  };

  class MemoryAppConfiguration {
    constructor(values) {
      this.values = new Map(Object.entries(values));
      this.listeners = new Map();
    }
    get(key) {
      return this.values.get(key);
    }
    async set(key, value) {
      this.values.set(key, value);
      for (const cb of this.listeners.get(key) ?? []) cb(value);
    }
    addChangeListener(key, cb) {
      if (!this.listeners.has(key)) this.listeners.set(key, new Set());
      this.listeners.get(key).add(cb);
    }
    removeChangeListener(key, cb) {
      this.listeners.get(key)?.delete(cb);
    }
  }

  // ILayoutStorage (services/ILayoutStorage.d.ts), namespaces ignored: there is one user.
  class MemoryLayoutStorage {
    constructor(layouts) {
      this.layouts = new Map(layouts.map((l) => [l.id, l]));
    }
    async list() {
      return [...this.layouts.values()];
    }
    async get(_ns, id) {
      return this.layouts.get(id);
    }
    async put(_ns, layout) {
      this.layouts.set(layout.id, layout);
      return layout;
    }
    async delete(_ns, id) {
      this.layouts.delete(id);
    }
    async migrateUnnamespacedLayouts() {}
    async importLayouts() {}
  }

  async function main() {
    const resp = await fetch("/layout.json");
    if (!resp.ok) throw new Error(`layout.json: HTTP ${resp.status}`);
    const data = await resp.json();
    const savedAt = new Date().toISOString();
    const layout = {
      id: LAYOUT_ID,
      name: "ghv_flight",
      permission: "CREATOR_WRITE",
      baseline: { data, savedAt },
      working: undefined,
      syncInfo: undefined,
    };
    // CurrentLayoutProvider re-selects the profile's current layout at start-up; the onboarding
    // entry keeps the 3D panel's one-time "Open settings..." tooltip from covering the scene.
    localStorage.setItem(
      "studio.profile-data",
      JSON.stringify({
        currentLayoutId: LAYOUT_ID,
        onboarding: { settingsTooltipShownForPanelTypes: ["3D"] },
      }),
    );
    localStorage.setItem("i18nextLng", "en");
    await window.initI18n();
    const app = React.createElement(window.App, {
      deepLinks: [window.location.href],
      appConfiguration: new MemoryAppConfiguration(CONFIG_DEFAULTS),
      dataSources: [new window.RemoteDataSourceFactory(), new window.FoxgloveWebSocketDataSourceFactory()],
      layoutStorage: new MemoryLayoutStorage([layout]),
      extensionLoaders: [],
      enableGlobalCss: true,
      enableLaunchPreferenceScreen: false,
    });
    ReactDOM.render(app, document.getElementById("root"));
    ghv.ready = true;
  }

  main().catch((err) => {
    ghv.errors.push(String(err && err.stack ? err.stack : err));
    console.error("ghv host: " + (err && err.stack ? err.stack : err));
  });
})();
