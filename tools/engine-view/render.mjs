#!/usr/bin/env node
// Headless three.js "engine view" of a kiln bake.
//
//   node render.mjs BAKE_DIR --out OUT.png [--width 512] [--height 512]
//        [--material lambert|standard] [--raw OUT.json] [--camera 0]
//        [--tonemap aces|reinhard] [--exposure SCALE] [--chromium /usr/bin/chromium]
//
// Serves BAKE_DIR and a page on 127.0.0.1 (a free port), loads BAKE_DIR/scene.glb in headless
// Chromium with GLTFLoader + MozLightmapPlugin, renders once from the glTF's camera into a
// float render target (no lights, no tone mapping, linear output), reads the pixels back:
// linear radiance in W/(m²·sr). Writes a tone-mapped sRGB PNG and, with --raw, the float RGB.

import { createServer } from 'node:http';
import { createReadStream, promises as fs } from 'node:fs';
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { deflateSync } from 'node:zlib';
import { chromium } from 'playwright-core';
import { CHROMIUM_ARGS } from './chromium.mjs';

const HERE = path.dirname( fileURLToPath( import.meta.url ) );
// The MOZ_lightmap plugin is the viewer's (viewer/moz-lightmap.js), the one module users import.
const PLUGIN = path.resolve( HERE, '../../viewer/moz-lightmap.js' );
const THREE_DIR = path.dirname( path.dirname( createRequire( import.meta.url ).resolve( 'three' ) ) );

const USAGE = `usage: node render.mjs BAKE_DIR --out OUT.png [--width 512] [--height 512]
       [--material lambert|standard] [--raw OUT.json] [--camera 0]
       [--tonemap aces|reinhard] [--exposure SCALE] [--chromium PATH] [--timeout SECONDS]`;

function parseArgs( argv ) {

	const opts = {
		bake: null, out: null, raw: null, width: 512, height: 512, material: 'lambert',
		camera: 0, tonemap: 'aces', exposure: null,
		chromium: process.env.CHROMIUM ?? '/usr/bin/chromium', timeout: 120,
	};
	const int = ( name, v ) => {

		const n = Number( v );
		if ( ! Number.isInteger( n ) || n < 1 || n > 16384 ) throw new Error( `--${ name } wants a positive integer, got '${ v }'` );
		return n;

	};

	for ( let i = 0; i < argv.length; i ++ ) {

		const a = argv[ i ];
		const value = () => {

			if ( i + 1 >= argv.length ) throw new Error( `${ a } needs a value` );
			return argv[ ++ i ];

		};

		switch ( a ) {

			case '--out': opts.out = value(); break;
			case '--raw': opts.raw = value(); break;
			case '--width': opts.width = int( 'width', value() ); break;
			case '--height': opts.height = int( 'height', value() ); break;
			case '--camera': opts.camera = Number( value() ); break;
			case '--material': opts.material = value(); break;
			case '--tonemap': opts.tonemap = value(); break;
			case '--exposure': opts.exposure = Number( value() ); break;
			case '--chromium': opts.chromium = value(); break;
			case '--timeout': opts.timeout = Number( value() ); break;
			case '-h': case '--help': console.log( USAGE ); process.exit( 0 ); break;
			default:
				if ( a.startsWith( '-' ) ) throw new Error( `unknown option ${ a }` );
				if ( opts.bake !== null ) throw new Error( `one BAKE_DIR only (got '${ opts.bake }' and '${ a }')` );
				opts.bake = a;

		}

	}

	if ( opts.bake === null || opts.out === null ) throw new Error( 'BAKE_DIR and --out are required' );
	if ( ! [ 'lambert', 'standard' ].includes( opts.material ) ) throw new Error( `--material is lambert or standard, not '${ opts.material }'` );
	if ( ! [ 'aces', 'reinhard' ].includes( opts.tonemap ) ) throw new Error( `--tonemap is aces or reinhard, not '${ opts.tonemap }'` );
	if ( opts.exposure !== null && ! ( opts.exposure > 0 ) ) throw new Error( '--exposure wants a positive number' );
	if ( ! Number.isInteger( opts.camera ) || opts.camera < 0 ) throw new Error( '--camera wants an index ≥ 0' );
	if ( ! ( opts.timeout > 0 ) ) throw new Error( '--timeout wants a positive number of seconds' );
	return opts;

}

// ---------------------------------------------------------------- HTTP server

const TYPES = {
	'.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
	'.mjs': 'text/javascript; charset=utf-8', '.json': 'application/json',
	'.glb': 'model/gltf-binary', '.gltf': 'model/gltf+json', '.bin': 'application/octet-stream',
	'.png': 'image/png', '.jpg': 'image/jpeg', '.jpeg': 'image/jpeg', '.ktx2': 'image/ktx2',
};

const PAGE = `<!doctype html>
<html><head><meta charset="utf-8"><title>kiln engine view</title>
<script type="importmap">
{ "imports": { "three": "/three/build/three.module.js", "three/addons/": "/three/examples/jsm/" } }
</script>
<style>html, body { margin: 0; background: #000; }</style>
</head><body><script type="module" src="/page.js"></script></body></html>`;

/** Maps a URL path under `prefix` to a file under `root`, refusing anything outside root. */
function under( root, prefix, urlPath ) {

	const rel = decodeURIComponent( urlPath.slice( prefix.length ) );
	const file = path.resolve( root, '.' + path.posix.normalize( '/' + rel ) );
	return file === root || file.startsWith( root + path.sep ) ? file : null;

}

async function serve( bakeDir ) {

	const server = createServer( async ( req, res ) => {

		const urlPath = new URL( req.url, 'http://localhost' ).pathname;
		let file = null;
		if ( urlPath === '/favicon.ico' ) {

			res.writeHead( 204 );
			res.end();
			return;

		} else if ( urlPath === '/' ) {

			res.writeHead( 200, { 'content-type': TYPES[ '.html' ] } );
			res.end( PAGE );
			return;

		} else if ( urlPath === '/page.js' ) {

			file = path.join( HERE, 'page.js' );

		} else if ( urlPath === '/moz-lightmap.js' ) {

			file = PLUGIN;

		} else if ( urlPath.startsWith( '/three/' ) ) {

			file = under( THREE_DIR, '/three/', urlPath );

		} else if ( urlPath.startsWith( '/bake/' ) ) {

			file = under( bakeDir, '/bake/', urlPath );

		}

		const stat = file && await fs.stat( file ).catch( () => null );
		if ( ! stat || ! stat.isFile() ) {

			res.writeHead( 404, { 'content-type': 'text/plain' } );
			res.end( 'not found\n' );
			return;

		}

		res.writeHead( 200, {
			'content-type': TYPES[ path.extname( file ).toLowerCase() ] ?? 'application/octet-stream',
			'content-length': stat.size,
			'cache-control': 'no-store',
		} );
		createReadStream( file ).pipe( res );

	} );

	await new Promise( ( resolve, reject ) => {

		server.once( 'error', reject );
		server.listen( 0, '127.0.0.1', resolve );

	} );
	return server;

}

// ---------------------------------------------------------------- tone mapping, PNG

/** Linear RGB (Float32, top row first) → tone-mapped sRGB bytes, and the exposure used. */
function toneMap( rgb, width, height, { tonemap, exposure } ) {

	const n = width * height;
	let logSum = 0, count = 0;
	for ( let i = 0; i < n; i ++ ) {

		const L = 0.2126 * rgb[ 3 * i ] + 0.7152 * rgb[ 3 * i + 1 ] + 0.0722 * rgb[ 3 * i + 2 ];
		if ( L > 0 && Number.isFinite( L ) ) {

			logSum += Math.log( L );
			count ++;

		}

	}

	// Log-average over the pixels that see something (the black background does not count).
	const logAverage = count > 0 ? Math.exp( logSum / count ) : 0;
	const scale = exposure ?? ( logAverage > 0 ? 0.18 / logAverage : 1 );

	const curve = tonemap === 'reinhard'
		? ( x ) => x / ( 1 + x )
		: ( x ) => ( x * ( 2.51 * x + 0.03 ) ) / ( x * ( 2.43 * x + 0.59 ) + 0.14 ); // ACES fit (Narkowicz 2015)
	const srgb = ( x ) => {

		x = Math.min( 1, Math.max( 0, x ) );
		return x <= 0.0031308 ? 12.92 * x : 1.055 * Math.pow( x, 1 / 2.4 ) - 0.055;

	};

	const bytes = new Uint8Array( n * 3 );
	for ( let i = 0; i < 3 * n; i ++ ) {

		const v = rgb[ i ];
		bytes[ i ] = Math.round( 255 * srgb( curve( Number.isFinite( v ) ? Math.max( 0, v ) * scale : 0 ) ) );

	}

	return { bytes, logAverage, scale, litPixels: count };

}

const CRC_TABLE = ( () => {

	const t = new Uint32Array( 256 );
	for ( let n = 0; n < 256; n ++ ) {

		let c = n;
		for ( let k = 0; k < 8; k ++ ) c = c & 1 ? 0xedb88320 ^ ( c >>> 1 ) : c >>> 1;
		t[ n ] = c >>> 0;

	}

	return t;

} )();

function crc32( buf ) {

	let c = 0xffffffff;
	for ( let i = 0; i < buf.length; i ++ ) c = CRC_TABLE[ ( c ^ buf[ i ] ) & 0xff ] ^ ( c >>> 8 );
	return ( c ^ 0xffffffff ) >>> 0;

}

/** 8-bit RGB PNG, with an sRGB chunk. */
function encodePng( rgbBytes, width, height ) {

	const chunk = ( type, data ) => {

		const out = Buffer.alloc( 12 + data.length );
		out.writeUInt32BE( data.length, 0 );
		out.write( type, 4, 'latin1' );
		data.copy( out, 8 );
		out.writeUInt32BE( crc32( out.subarray( 4, 8 + data.length ) ), 8 + data.length );
		return out;

	};

	const ihdr = Buffer.alloc( 13 );
	ihdr.writeUInt32BE( width, 0 );
	ihdr.writeUInt32BE( height, 4 );
	ihdr[ 8 ] = 8; // bit depth
	ihdr[ 9 ] = 2; // colour type: RGB
	const stride = width * 3;
	const raw = Buffer.alloc( ( stride + 1 ) * height );
	for ( let y = 0; y < height; y ++ ) {

		raw[ y * ( stride + 1 ) ] = 0; // filter: none
		Buffer.from( rgbBytes.buffer, rgbBytes.byteOffset + y * stride, stride ).copy( raw, y * ( stride + 1 ) + 1 );

	}

	return Buffer.concat( [
		Buffer.from( [ 0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a ] ),
		chunk( 'IHDR', ihdr ),
		chunk( 'sRGB', Buffer.from( [ 0 ] ) ),
		chunk( 'IDAT', deflateSync( raw, { level: 6 } ) ),
		chunk( 'IEND', Buffer.alloc( 0 ) ),
	] );

}

// ---------------------------------------------------------------- main

async function main() {

	let opts;
	try {

		opts = parseArgs( process.argv.slice( 2 ) );

	} catch ( e ) {

		console.error( `render.mjs: ${ e.message }\n${ USAGE }` );
		process.exit( 2 );

	}

	const bakeDir = path.resolve( opts.bake );
	const glb = path.join( bakeDir, 'scene.glb' );
	if ( ! ( await fs.stat( glb ).catch( () => null ) )?.isFile() ) throw new Error( `no scene.glb in ${ bakeDir }` );

	const server = await serve( bakeDir );
	const origin = `http://127.0.0.1:${ server.address().port }`;
	let browser = null;
	try {

		browser = await chromium.launch( {
			executablePath: opts.chromium, headless: true, args: CHROMIUM_ARGS, timeout: opts.timeout * 1000,
		} );
		const page = await browser.newPage( { viewport: { width: 64, height: 64 } } );
		const pageErrors = [];
		page.on( 'response', ( r ) => {

			if ( r.status() >= 400 ) console.error( `[page] ${ r.status() } for ${ r.url() }` );

		} );
		page.on( 'pageerror', ( e ) => pageErrors.push( e.message ) );
		page.on( 'console', ( m ) => {

			// SwiftShader says "GPU stall due to ReadPixels" for the one read-back: expected.
			if ( m.text().includes( 'GPU stall due to ReadPixels' ) ) return;
			if ( m.type() === 'error' || m.type() === 'warning' ) console.error( `[page ${ m.type() }] ${ m.text() }` );

		} );

		await page.goto( origin + '/' );
		await page.waitForFunction( () => window.kilnReady === true, null, { timeout: opts.timeout * 1000 } )
			.catch( ( e ) => {

				throw new Error( `the page did not start: ${ pageErrors.join( '; ' ) || e.message }` );

			} );

		let timer;
		const result = await Promise.race( [
			page.evaluate( ( args ) => window.kilnRender( args ), {
				url: '/bake/scene.glb', width: opts.width, height: opts.height,
				material: opts.material, camera: opts.camera,
			} ),
			new Promise( ( _, reject ) => {

				timer = setTimeout( () => reject( new Error( `no image after ${ opts.timeout } s` ) ), opts.timeout * 1000 );

			} ),
		] ).finally( () => clearTimeout( timer ) );

		// RGBA float, bottom row first → RGB float, top row first.
		const { width, height } = opts;
		const rgbaBytes = Buffer.from( result.rgba, 'base64' );
		const rgba = new Float32Array( rgbaBytes.buffer, rgbaBytes.byteOffset, width * height * 4 );
		const rgb = new Float32Array( width * height * 3 );
		for ( let y = 0; y < height; y ++ ) {

			const src = ( height - 1 - y ) * width;
			for ( let x = 0; x < width; x ++ ) {

				for ( let c = 0; c < 3; c ++ ) rgb[ 3 * ( y * width + x ) + c ] = rgba[ 4 * ( src + x ) + c ];

			}

		}

		const tm = toneMap( rgb, width, height, opts );
		await fs.mkdir( path.dirname( path.resolve( opts.out ) ), { recursive: true } );
		await fs.writeFile( opts.out, encodePng( tm.bytes, width, height ) );

		let maxL = 0, sum = [ 0, 0, 0 ];
		for ( let i = 0; i < width * height; i ++ ) {

			for ( let c = 0; c < 3; c ++ ) sum[ c ] += rgb[ 3 * i + c ];
			maxL = Math.max( maxL, 0.2126 * rgb[ 3 * i ] + 0.7152 * rgb[ 3 * i + 1 ] + 0.0722 * rgb[ 3 * i + 2 ] );

		}

		const meta = {
			glb,
			three: result.three,
			gl: result.gl,
			camera: result.camera,
			material: opts.material,
			scene: result.stats,
			meanRadiance: sum.map( ( s ) => s / ( width * height ) ),
			maxLuminance: maxL,
			logAverageLuminance: tm.logAverage,
			exposure: tm.scale,
			tonemap: opts.tonemap,
		};

		if ( opts.raw !== null ) {

			const raw = {
				width, height,
				channels: 'RGB',
				dtype: 'float32',
				byteOrder: 'little',
				rows: 'top-to-bottom',
				units: 'W/(m^2 sr), linear Rec.709/sRGB primaries (outgoing radiance; background 0)',
				...meta,
				data: Buffer.from( rgb.buffer ).toString( 'base64' ),
			};
			await fs.mkdir( path.dirname( path.resolve( opts.raw ) ), { recursive: true } );
			await fs.writeFile( opts.raw, JSON.stringify( raw ) );

		}

		console.log( JSON.stringify( { out: opts.out, raw: opts.raw, ...meta } ) );

	} finally {

		if ( browser ) await browser.close();
		server.close();

	}

}

main().catch( ( e ) => {

	console.error( `render.mjs: ${ e.message ?? e }` );
	process.exit( 1 );

} );
