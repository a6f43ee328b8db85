// How render.mjs and check-viewer.mjs start Debian's Chromium headless (through playwright-core).
export const CHROMIUM_ARGS = [
	'--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
	// Without these Chromium's start-up connections fail on a closed network.
	'--disable-background-networking', '--disable-component-update', '--disable-sync',
	// WebGL2 from SwiftShader (software); Chromium ≥ 137 wants the "unsafe" flag for it.
	'--use-angle=swiftshader', '--enable-unsafe-swiftshader',
];
