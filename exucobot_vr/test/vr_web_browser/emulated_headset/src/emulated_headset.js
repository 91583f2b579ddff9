// An emulated Meta Quest 3 with Touch controllers (iwer), for the browser tests: the test moves
// `window.emulatedHeadset.controllers.right` and presses its trigger over the DevTools protocol.
import { XRDevice, metaQuest3 } from "iwer";

const device = new XRDevice(metaQuest3);
device.installRuntime({ forceInstall: true }); // headless Chromium has a navigator.xr without devices
window.emulatedHeadset = device;
