// The page side of render.mjs: loads BAKE_DIR/scene.glb with GLTFLoader + MozLightmapPlugin,
// renders it once from the glTF's camera into a float render target and hands the linear
// RGBA pixels (W/(m²·sr), rows bottom to top as WebGL reads them) back to node as base64.

import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { MozLightmapPlugin } from '/moz-lightmap.js';

function toBase64( bytes ) {

	let s = '';
	const chunk = 0x8000;
	for ( let i = 0; i < bytes.length; i += chunk ) {

		s += String.fromCharCode.apply( null, bytes.subarray( i, i + chunk ) );

	}

	return btoa( s );

}

function glInfo( gl ) {

	const dbg = gl.getExtension( 'WEBGL_debug_renderer_info' );
	return {
		version: gl.getParameter( gl.VERSION ),
		renderer: dbg ? gl.getParameter( dbg.UNMASKED_RENDERER_WEBGL ) : gl.getParameter( gl.RENDERER ),
		colorBufferFloat: gl.getExtension( 'EXT_color_buffer_float' ) !== null,
	};

}

window.kilnRender = async function ( { url, width, height, material, camera: cameraIndex } ) {

	const canvas = document.createElement( 'canvas' );
	canvas.width = width;
	canvas.height = height;
	document.body.appendChild( canvas );

	const gl = canvas.getContext( 'webgl2', { antialias: false, alpha: false } );
	if ( ! gl ) throw new Error( 'WebGL2 is not available in this browser' );
	const info = glInfo( gl );
	if ( ! info.colorBufferFloat ) throw new Error( `EXT_color_buffer_float is missing (${ info.renderer }): cannot render into a float target` );

	const renderer = new THREE.WebGLRenderer( { canvas, context: gl, antialias: false } );
	renderer.setPixelRatio( 1 );
	renderer.setSize( width, height, false );
	renderer.outputColorSpace = THREE.LinearSRGBColorSpace; // read-back = linear radiance
	renderer.toneMapping = THREE.NoToneMapping;
	renderer.setClearColor( 0x000000, 1 );

	const loader = new GLTFLoader();
	loader.register( ( parser ) => new MozLightmapPlugin( parser, { material } ) );
	const gltf = await loader.loadAsync( url );

	const scene = gltf.scene;
	scene.background = null;

	if ( gltf.cameras.length === 0 ) throw new Error( 'scene.glb has no camera' );
	if ( cameraIndex >= gltf.cameras.length ) throw new Error( `camera ${ cameraIndex } asked, scene.glb has ${ gltf.cameras.length }` );
	const camera = gltf.cameras[ cameraIndex ];
	if ( camera.isPerspectiveCamera ) camera.aspect = width / height;
	camera.updateProjectionMatrix();

	const stats = { meshes: 0, materials: {}, lightMapped: 0, lights: 0 };
	const seen = new Set();
	scene.traverse( ( o ) => {

		if ( o.isLight ) stats.lights ++;
		if ( ! o.isMesh ) return;
		stats.meshes ++;
		for ( const m of Array.isArray( o.material ) ? o.material : [ o.material ] ) {

			if ( seen.has( m ) ) continue;
			seen.add( m );
			stats.materials[ m.type ] = ( stats.materials[ m.type ] ?? 0 ) + 1;
			if ( m.lightMap ) stats.lightMapped ++;

		}

	} );

	const target = new THREE.WebGLRenderTarget( width, height, {
		type: THREE.FloatType,
		format: THREE.RGBAFormat,
		colorSpace: THREE.LinearSRGBColorSpace,
		minFilter: THREE.NearestFilter,
		magFilter: THREE.NearestFilter,
		generateMipmaps: false,
		depthBuffer: true,
		samples: 0,
	} );

	renderer.setRenderTarget( target );
	renderer.clear();
	renderer.render( scene, camera );

	const pixels = new Float32Array( width * height * 4 );
	renderer.readRenderTargetPixels( target, 0, 0, width, height, pixels );
	renderer.setRenderTarget( null );

	const glError = gl.getError();
	if ( glError !== gl.NO_ERROR ) throw new Error( `WebGL error 0x${ glError.toString( 16 ) } after rendering` );

	target.dispose();
	renderer.dispose();

	return {
		rgba: toBase64( new Uint8Array( pixels.buffer ) ),
		three: THREE.REVISION,
		gl: info,
		camera: { name: camera.name, type: camera.type, fov: camera.fov, aspect: camera.aspect },
		stats,
	};

};

window.kilnReady = true;
