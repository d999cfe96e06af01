// Headset emulation for tests and for trying the VR mode without a headset: IWER installs an
// emulated Meta Quest 3 with two controllers as navigator.xr. The test drives it through
// window.deimosXR (an iwer XRDevice).
import { XRDevice, metaQuest3 } from 'iwer';

const device = new XRDevice(metaQuest3);
device.installRuntime({ forceInstall: true });
device.position.set(0, 1.64, 0);
(window as unknown as { deimosXR: XRDevice }).deimosXR = device;
