#!/usr/bin/env node
// Opens kiln's web viewer in headless Chromium and tries every light-map switch.
//
//   node check-viewer.mjs URL [--screenshots DIR] [--chromium PATH] [--timeout 60]
//
// URL is what `kiln view` prints. For each light-map source the bake has (scene.glb, photon,
// radiosity, none) and each component (total, direct, indirect), it switches the page, waits
// until the maps are in place and reads the canvas back. Prints one JSON line: the viewer's
// state (pages, light-mapped materials, the pages its materials use), per switch the mean
// sRGB value of the canvas, failed requests and page errors. Exit 1 on any of those. A bake
// with probes.json: the fraction of the canvas's pixels that change when the probe-lit sphere
// is hidden.

import { promises as fs } from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { CHROMIUM_ARGS } from './chromium.mjs';

function parseArgs( argv ) {

	const opts = { url: null, screenshots: null, chromium: process.env.CHROMIUM ?? '/usr/bin/chromium', timeout: 60 };
	for ( let i = 0; i < argv.length; i ++ ) {

		const a = argv[ i ];
		const value = () => {

			if ( i + 1 >= argv.length ) throw new Error( `${ a } needs a value` );
			return argv[ ++ i ];

		};

		if ( a === '--screenshots' ) opts.screenshots = value();
		else if ( a === '--chromium' ) opts.chromium = value();
		else if ( a === '--timeout' ) opts.timeout = Number( value() );
		else if ( a.startsWith( '-' ) || opts.url !== null ) throw new Error( `unexpected argument ${ a }` );
		else opts.url = a;

	}

	if ( opts.url === null ) throw new Error( 'usage: node check-viewer.mjs URL [--screenshots DIR] [--chromium PATH] [--timeout 60]' );
	if ( ! ( opts.timeout > 0 ) ) throw new Error( '--timeout wants a positive number of seconds' );
	return opts;

}

/** The mean sRGB value (0 to 1) of the PNG screenshot `shot`, decoded in `page`. */
function meanOf( page, shot ) {

	return page.evaluate( async ( b64 ) => {

		const img = new Image();
		img.src = `data:image/png;base64,${ b64 }`;
		await img.decode();
		const c = new OffscreenCanvas( img.width, img.height ).getContext( '2d' );
		c.drawImage( img, 0, 0 );
		const d = c.getImageData( 0, 0, img.width, img.height ).data;
		let sum = 0;
		for ( let i = 0; i < d.length; i += 4 ) sum += ( d[ i ] + d[ i + 1 ] + d[ i + 2 ] ) / 3;
		return sum / ( d.length / 4 ) / 255;

	}, shot.toString( 'base64' ) );

}

async function main() {

	const opts = parseArgs( process.argv.slice( 2 ) );
	const browser = await chromium.launch( { executablePath: opts.chromium, headless: true, args: CHROMIUM_ARGS, timeout: opts.timeout * 1000 } );
	const failures = [];
	try {

		const page = await browser.newPage( { viewport: { width: 640, height: 480 } } );
		page.setDefaultTimeout( opts.timeout * 1000 );
		page.on( 'response', ( r ) => {

			if ( r.status() >= 400 ) failures.push( `HTTP ${ r.status() } for ${ r.url() }` );

		} );
		page.on( 'pageerror', ( e ) => failures.push( `page error: ${ e.message }` ) );

		await page.goto( opts.url );
		await page.waitForFunction( () => window.kilnViewer?.ready === true || window.kilnViewer?.error !== null );
		const state = await page.evaluate( () => ( { ...window.kilnViewer } ) );
		if ( state.error !== null ) throw new Error( `the viewer failed: ${ state.error }` );

		const sources = [ 'glb', ...state.methods, 'none' ];
		const views = [];
		for ( const source of sources ) {

			const components = source === 'glb' || source === 'none' ? [ 'total' ] : [ 'total', 'direct', 'indirect' ];
			for ( const component of components ) {

				const started = Date.now();
				await page.check( `input[name=source][value=${ source }]` );
				if ( source !== 'glb' && source !== 'none' ) await page.check( `input[name=component][value=${ component }]` );
				await page.waitForFunction( ( [ s, c ] ) => {

					const v = window.kilnViewer;
					const lit = s !== 'glb' && s !== 'none';
					return v.source === s && ( ! lit || v.component === c ) && ! document.getElementById( 'status' ).textContent.startsWith( 'loading' );

				}, [ source, component ] );
				// Two frames, so the new maps are drawn.
				await page.evaluate( () => new Promise( ( r ) => requestAnimationFrame( () => requestAnimationFrame( r ) ) ) );
				const shot = await page.locator( 'canvas' ).screenshot();
				if ( opts.screenshots !== null ) {

					await fs.mkdir( opts.screenshots, { recursive: true } );
					await fs.writeFile( path.join( opts.screenshots, `${ source }-${ component }.png` ), shot );

				}

				const mean = await meanOf( page, shot );
				views.push( { source, component, mean, ms: Date.now() - started } );

			}

		}

		// A bake with probes: the probe-lit sphere shows (on by default), and hides when unchecked.
		let probeView = null;
		if ( state.probes > 0 ) {

			await page.check( 'input[name=source][value=glb]' );
			const shoot = async ( name ) => {

				await page.evaluate( () => new Promise( ( r ) => requestAnimationFrame( () => requestAnimationFrame( r ) ) ) );
				const shot = await page.locator( 'canvas' ).screenshot();
				if ( opts.screenshots !== null ) await fs.writeFile( path.join( opts.screenshots, `probes-${ name }.png` ), shot );
				return shot;

			};

			const withSphere = await shoot( 'sphere' );
			await page.uncheck( 'input[name=probe-object]' );
			const without = await shoot( 'none' );
			await page.check( 'input[name=probe-object]' );
			const changed = await page.evaluate( async ( [ a, b ] ) => {

				const pixels = async ( b64 ) => {

					const img = new Image();
					img.src = `data:image/png;base64,${ b64 }`;
					await img.decode();
					const c = new OffscreenCanvas( img.width, img.height ).getContext( '2d' );
					c.drawImage( img, 0, 0 );
					return c.getImageData( 0, 0, img.width, img.height ).data;

				};

				const [ da, db ] = [ await pixels( a ), await pixels( b ) ];
				let n = 0;
				for ( let i = 0; i < da.length; i += 4 ) {

					if ( Math.max( Math.abs( da[ i ] - db[ i ] ), Math.abs( da[ i + 1 ] - db[ i + 1 ] ), Math.abs( da[ i + 2 ] - db[ i + 2 ] ) ) > 8 ) n ++;

				}

				return n / ( da.length / 4 );

			}, [ withSphere.toString( 'base64' ), without.toString( 'base64' ) ] );
			probeView = { probes: state.probes, changed, withSphere: await meanOf( page, withSphere ) };

		}

		const error = await page.evaluate( () => window.kilnViewer.error );
		if ( error !== null ) failures.push( `viewer error: ${ error }` );
		console.log( JSON.stringify( { pages: state.pages, methods: state.methods, lightMapped: state.lightMapped, pagesShown: state.pagesShown, views, probeView, failures } ) );

	} finally {

		await browser.close();

	}

	if ( failures.length > 0 ) process.exit( 1 );

}

main().catch( ( e ) => {

	console.error( `check-viewer.mjs: ${ e.message ?? e }` );
	process.exit( 1 );

} );
