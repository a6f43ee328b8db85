// kiln's web viewer: a bake's scene.glb in three.js, lit by its light maps only.
//
// The bake is read from `bake/` beside this page (what `kiln view DIR` serves) or from the
// folder named by `?bake=URL`. Everything is a static file: report.json says which methods
// and how many atlas pages the bake has; scene.glb holds the geometry, the materials and one
// 8-bit light-map texture per page (MOZ_lightmap, read by moz-lightmap.js); the switches load
// the float pages METHOD/COMPONENT[-PAGE].exr instead, page by page, each primitive keeping
// the page its material points at (the texture's extras.kiln.page). A bake made with
// `--probes` also has probes.json: a white Lambert sphere, drawn in a second pass over the
// light-mapped scene, is lit by a three.js LightProbe holding the SH of its 8 nearest probes.

import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { EXRLoader } from 'three/addons/loaders/EXRLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { decodeRgbmLightMaps, MozLightmapPlugin, MOZ_LIGHTMAP, toLambert } from './moz-lightmap.js';

const bake = new URL( new URLSearchParams( location.search ).get( 'bake' ) ?? 'bake/', location.href );
if ( ! bake.pathname.endsWith( '/' ) ) bake.pathname += '/';

const form = document.getElementById( 'panel' );
const statusLine = document.getElementById( 'status' );
const images = document.getElementById( 'images' );

/** What the page shows, for a person and for tests (`window.kilnViewer`). */
const state = { ready: false, error: null, pages: 0, methods: [], lightMapped: 0, pagesShown: [], source: 'glb', component: 'total', material: 'lambert', probes: 0, probeObject: false };
window.kilnViewer = state;

function setStatus( text, isError = false ) {

	statusLine.textContent = text;
	if ( isError ) state.error = text;

}

async function fetchJson( url ) {

	const response = await fetch( url );
	if ( ! response.ok ) throw new Error( `${ url }: HTTP ${ response.status }` );
	return response.json();

}

// ------------------------------------------------------------------ renderer and camera

const canvas = document.getElementById( 'view' );
const renderer = new THREE.WebGLRenderer( { canvas, antialias: true } );
renderer.setPixelRatio( window.devicePixelRatio );
renderer.outputColorSpace = THREE.SRGBColorSpace;
renderer.toneMapping = THREE.ACESFilmicToneMapping;
renderer.setClearColor( 0x000000, 1 );

const camera = new THREE.PerspectiveCamera( 45, 1, 0.01, 1000 );
const controls = new OrbitControls( camera, canvas );
let home = null; // the glTF camera's pose: { position, target, fov, near, far }

function resize() {

	renderer.setSize( window.innerWidth, window.innerHeight, false );
	camera.aspect = window.innerWidth / Math.max( 1, window.innerHeight );
	camera.updateProjectionMatrix();

}

function goHome() {

	if ( home === null ) return;
	camera.position.copy( home.position );
	camera.fov = home.fov;
	camera.near = home.near;
	camera.far = home.far;
	controls.target.copy( home.target );
	camera.updateProjectionMatrix();
	controls.update();

}

/** The first glTF camera's pose (or one framing the scene), orbiting the scene's centre. */
function homeFrom( gltf ) {

	const box = new THREE.Box3().setFromObject( gltf.scene );
	const centre = box.getCenter( new THREE.Vector3() );
	const radius = Math.max( box.getSize( new THREE.Vector3() ).length() / 2, 1e-3 );
	const source = gltf.cameras[ 0 ];
	if ( source === undefined ) {

		return { position: centre.clone().add( new THREE.Vector3( 0, 0, 2.5 * radius ) ), target: centre, fov: 45, near: radius / 100, far: radius * 100 };

	}

	source.updateWorldMatrix( true, false );
	const position = source.getWorldPosition( new THREE.Vector3() );
	const forward = source.getWorldDirection( new THREE.Vector3() );
	// Orbit about the point straight ahead, as far away as the scene's centre.
	const target = position.clone().addScaledVector( forward, Math.max( position.distanceTo( centre ), radius / 10 ) );
	return {
		position, target,
		fov: source.isPerspectiveCamera ? source.fov : 45,
		near: source.near ?? radius / 100,
		far: Math.max( source.far ?? 0, radius * 100 ),
	};

}

// ------------------------------------------------------------------ light maps

/**
 * One light-mapped material of scene.glb: its Standard and Lambert forms, its atlas page and
 * the glb's own light map (sRGB or RGBM PNG × intensity).
 */
class LightMapped {

	constructor( standard, page ) {

		this.standard = standard;
		this.lambert = toLambert( standard );
		decodeRgbmLightMaps( this.lambert );
		this.page = page;
		this.glbMap = standard.lightMap;
		this.glbIntensity = standard.lightMapIntensity;

	}

	/** Sets `map` (null: none) with `intensity` on both forms. */
	setLightMap( map, intensity ) {

		for ( const material of [ this.standard, this.lambert ] ) {

			const transfer = ( m ) => m?.userData?.kilnTransfer ?? 'sRGB';
			if ( ( material.lightMap === null ) !== ( map === null ) || transfer( material.lightMap ) !== transfer( map ) ) material.needsUpdate = true;
			material.lightMap = map;
			material.lightMapIntensity = intensity;

		}

	}

}

const exrLoader = new EXRLoader().setDataType( THREE.HalfFloatType );
const exrPages = new Map(); // 'photon/total-3' -> Promise<DataTexture>

/** `METHOD/COMPONENT[-PAGE].exr` as a linear light map on UV channel `channel`. */
function exrPage( method, component, page, channel ) {

	const name = `${ method }/${ component }${ page > 0 ? `-${ page }` : '' }`;
	if ( ! exrPages.has( name ) ) {

		exrPages.set( name, exrLoader.loadAsync( new URL( `${ name }.exr`, bake ).href ).then( ( texture ) => {

			// EXRLoader puts the file's last row first (three's v = 0 at the bottom); glTF's
			// TEXCOORD_1 has v = 0 at the image's top row, as kiln writes it: flip back.
			const { data, width, height } = texture.image;
			const row = width * 4;
			const swap = new data.constructor( row );
			for ( let y = 0; y < height >> 1; y ++ ) {

				const a = y * row, b = ( height - 1 - y ) * row;
				swap.set( data.subarray( a, a + row ) );
				data.copyWithin( a, b, b + row );
				data.set( swap, b );

			}

			texture.colorSpace = THREE.LinearSRGBColorSpace;
			texture.channel = channel;
			texture.minFilter = THREE.LinearFilter;
			texture.magFilter = THREE.LinearFilter;
			texture.generateMipmaps = false;
			texture.needsUpdate = true;
			return texture;

		} ) );

	}

	return exrPages.get( name );

}

// ------------------------------------------------------------------ the atlas and comparison images

function figure( src, caption ) {

	const fig = document.createElement( 'figure' );
	const img = document.createElement( 'img' );
	img.src = new URL( src, bake ).href;
	img.alt = caption;
	img.loading = 'lazy';
	const cap = document.createElement( 'figcaption' );
	cap.textContent = caption;
	fig.append( img, cap );
	return fig;

}

function showImages( which, report ) {

	images.replaceChildren();
	if ( which === 'atlas' ) {

		for ( const method of state.methods ) {

			for ( let page = 0; page < state.pages; page ++ ) {

				const suffix = page > 0 ? `-${ page }` : '';
				images.append( figure( `${ method }/total${ suffix }.png`, `${ method}, page ${ page } (total, tone-mapped; checker: no surface)` ) );

			}

		}

	} else if ( which === 'compare' ) {

		const maps = [
			[ 'total', 'total light' ], [ 'direct', 'direct light' ], [ 'indirect', 'indirect light' ],
		];
		for ( const [ name, what ] of maps ) images.append( figure( `compare/${ name }.png`, `photon vs radiosity, ${ what }, atlas (red: photon brighter, blue: darker, ±50 %)` ) );
		for ( const [ name, what ] of maps ) images.append( figure( `compare/camera-${ name }.png`, `photon vs radiosity, ${ what }, seen from the camera` ) );
		images.append( figure( 'compare/radiosity-residual.svg', 'radiosity residual against solver step (log10)' ) );
		images.append( figure( 'compare/photon-convergence.svg', 'photon-map error against photon count (log10)' ) );

	}

	images.hidden = which === 'scene';
	if ( report.method !== 'both' && which === 'compare' ) images.textContent = 'no comparison maps: bake with --method both';

}

// ------------------------------------------------------------------ light probes

/** Probes nearest a point whose SH the LightProbe blends. */
const BLEND = 8;

/**
 * The probes of probes.json and a sphere lit by them. The sphere lives in a scene of its own,
 * so that the LightProbe lights it alone and not the light-mapped surfaces too.
 */
class ProbeLitSphere {

	constructor( file ) {

		const probes = file.probes;
		this.count = probes.length;
		this.positions = new Float32Array( probes.flatMap( ( p ) => p.position ) );
		this.sh = new Float32Array( probes.flatMap( ( p ) => p.sh.flat() ) ); // 27 per probe
		this.min = new THREE.Vector3( Infinity, Infinity, Infinity );
		this.max = new THREE.Vector3( - Infinity, - Infinity, - Infinity );
		for ( const p of probes ) {

			this.min.min( new THREE.Vector3( ...p.position ) );
			this.max.max( new THREE.Vector3( ...p.position ) );

		}

		this.scene = new THREE.Scene();
		this.probe = new THREE.LightProbe();
		const radius = Math.max( this.max.distanceTo( this.min ) * 0.03, 1e-3 );
		this.mesh = new THREE.Mesh(
			new THREE.SphereGeometry( radius, 48, 24 ),
			new THREE.MeshLambertMaterial( { color: new THREE.Color( 0.8, 0.8, 0.8 ) } ),
		);
		this.scene.add( this.probe, this.mesh );

	}

	/** The slider fractions (0 to 1 across the probes' bounds) of the probe nearest their centre. */
	startFractions() {

		const centre = this.min.clone().add( this.max ).multiplyScalar( 0.5 );
		const [ nearest ] = this.nearest( centre, 1 );
		const p = new THREE.Vector3().fromArray( this.positions, 3 * nearest );
		const size = this.max.clone().sub( this.min );
		return [ 'x', 'y', 'z' ].map( ( a ) => size[ a ] > 0 ? ( p[ a ] - this.min[ a ] ) / size[ a ] : 0.5 );

	}

	/** Indices of the `k` probes nearest `point`. */
	nearest( point, k ) {

		const d2 = new Float32Array( this.count );
		for ( let i = 0; i < this.count; i ++ ) {

			const dx = this.positions[ 3 * i ] - point.x, dy = this.positions[ 3 * i + 1 ] - point.y, dz = this.positions[ 3 * i + 2 ] - point.z;
			d2[ i ] = dx * dx + dy * dy + dz * dz;

		}

		return [ ...d2.keys() ].sort( ( a, b ) => d2[ a ] - d2[ b ] ).slice( 0, k );

	}

	/** Moves the sphere to fractions `f` of the probes' bounds and blends the nearest probes' SH there, weighted by 1/d². */
	moveTo( f ) {

		const point = new THREE.Vector3( ...f ).multiply( this.max.clone().sub( this.min ) ).add( this.min );
		this.mesh.position.copy( point );
		const blend = new Float32Array( 27 );
		let total = 0;
		for ( const i of this.nearest( point, BLEND ) ) {

			const d2 = point.distanceToSquared( new THREE.Vector3().fromArray( this.positions, 3 * i ) );
			const w = 1 / ( d2 + 1e-8 );
			total += w;
			for ( let c = 0; c < 27; c ++ ) blend[ c ] += w * this.sh[ 27 * i + c ];

		}

		this.probe.sh.fromArray( blend.map( ( v ) => v / total ) );

	}

}

// ------------------------------------------------------------------ main

async function main() {

	const report = await fetchJson( new URL( 'report.json', bake ).href );
	state.pages = report.atlas?.pages ?? 1;
	state.methods = report.method === 'both' ? [ 'photon', 'radiosity' ] : [ report.method ];
	document.getElementById( 'title' ).textContent = `kiln view: ${ report.scene }`;
	document.title = `kiln view: ${ report.scene }`;

	const loader = new GLTFLoader();
	loader.register( ( parser ) => new MozLightmapPlugin( parser ) );
	const gltf = await loader.loadAsync( new URL( 'scene.glb', bake ).href );
	const json = gltf.parser.json;

	// Every light-mapped material, with its atlas page.
	const lightMapped = new Map(); // MeshStandardMaterial -> LightMapped
	const meshes = [];
	let unnumbered = false;
	gltf.scene.traverse( ( object ) => {

		if ( ! object.isMesh || ! object.material?.lightMap ) return;
		const standard = object.material;
		if ( ! lightMapped.has( standard ) ) {

			const index = gltf.parser.associations.get( standard )?.materials;
			const textureIndex = json.materials?.[ index ]?.extensions?.[ MOZ_LIGHTMAP ]?.index;
			const page = json.textures?.[ textureIndex ]?.extras?.kiln?.page;
			if ( typeof page !== 'number' ) unnumbered = true;
			lightMapped.set( standard, new LightMapped( standard, page ?? 0 ) );

		}

		meshes.push( { mesh: object, entry: lightMapped.get( standard ) } );

	} );
	state.lightMapped = lightMapped.size;
	state.pagesShown = [ ...new Set( [ ...lightMapped.values() ].map( ( e ) => e.page ) ) ].sort( ( a, b ) => a - b );

	const scene = gltf.scene;
	scene.background = new THREE.Color( 0x000000 );
	home = homeFrom( gltf );
	resize();
	goHome();

	// Light probes, when the bake has them (report.json says so, and nothing is fetched otherwise).
	const sphere = report.probes === undefined ? null : new ProbeLitSphere( await fetchJson( new URL( 'probes.json', bake ).href ) );
	if ( sphere !== null ) {

		state.probes = sphere.count;
		document.getElementById( 'probe-panel' ).hidden = false;
		document.getElementById( 'probe-note' ).textContent = `${ sphere.count } probes (probes.json); the sphere takes the SH of the ${ BLEND } nearest`;
		sphere.startFractions().forEach( ( f, i ) => {

			form.elements[ `probe-${ 'xyz'[ i ] }` ].value = f;

		} );

	}

	const glbMethod = state.methods[ 0 ]; // the .glb carries the photon maps when there are some
	const sourceNote = document.getElementById( 'source-note' );
	const enable = ( name, value, on ) => {

		const input = form.querySelector( `input[name=${ name }][value=${ value }]` );
		input.disabled = ! on;
		input.parentElement.classList.toggle( 'off', ! on );

	};

	for ( const method of [ 'photon', 'radiosity' ] ) enable( 'source', method, state.methods.includes( method ) );
	enable( 'show', 'compare', report.method === 'both' );

	let applied = 0; // so that a slow EXR load does not overwrite a later choice
	async function apply() {

		// (FormData would leave out the disabled switches.)
		const checked = ( name ) => form.querySelector( `input[name=${ name }]:checked` ).value;
		state.source = checked( 'source' );
		state.component = checked( 'component' );
		state.material = checked( 'material' );
		const exposure = Number( form.elements.exposure.value );
		renderer.toneMappingExposure = Math.pow( 2, exposure );
		document.getElementById( 'exposure-value' ).textContent = `${ exposure >= 0 ? '+' : '' }${ exposure.toFixed( 1 ) } EV`;

		for ( const value of [ 'total', 'direct', 'indirect' ] ) enable( 'component', value, state.source === 'photon' || state.source === 'radiosity' );
		sourceNote.textContent = {
			glb: `the 8-bit maps in scene.glb (${ glbMethod }, total), as an app loads them`,
			photon: 'photon/*.exr: the float maps',
			radiosity: 'radiosity/*.exr: the float maps',
			none: 'no light map: what stock GLTFLoader shows (only emitters)',
		}[ state.source ] + ( unnumbered ? '; this scene.glb does not number its pages: bake again to switch maps' : '' );

		for ( const { mesh, entry } of meshes ) mesh.material = state.material === 'lambert' ? entry.lambert : entry.standard;
		if ( sphere !== null ) {

			state.probeObject = form.elements[ 'probe-object' ].checked;
			sphere.mesh.visible = state.probeObject;
			sphere.moveTo( [ 'x', 'y', 'z' ].map( ( a ) => Number( form.elements[ `probe-${ a }` ].value ) ) );

		}

		const call = ++ applied;
		const entries = [ ...lightMapped.values() ];
		if ( state.source === 'glb' ) {

			for ( const e of entries ) e.setLightMap( e.glbMap, e.glbIntensity );

		} else if ( state.source === 'none' ) {

			for ( const e of entries ) e.setLightMap( null, 1 );

		} else {

			setStatus( 'loading light maps…' );
			const maps = await Promise.all( entries.map( ( e ) => exrPage( state.source, state.component, e.page, e.glbMap.channel ) ) );
			if ( call !== applied ) return;
			entries.forEach( ( e, i ) => e.setLightMap( maps[ i ], 1 ) );

		}

		setStatus( `${ state.pages } atlas page${ state.pages === 1 ? '' : 's' }, ${ state.lightMapped } light-mapped materials` );
		showImages( checked( 'show' ), report );

	}

	// Drawn when something changes, not every frame: a still view costs nothing.
	const draw = () => {

		renderer.render( scene, camera );
		if ( sphere === null || ! state.probeObject ) return;
		// Over the scene, with its depth buffer: the walls still hide the sphere behind them.
		renderer.autoClear = false;
		renderer.render( sphere.scene, camera );
		renderer.autoClear = true;

	};
	controls.addEventListener( 'change', draw );
	form.addEventListener( 'input', () => apply().then( draw ).catch( fail ) );
	document.getElementById( 'reset' ).addEventListener( 'click', () => {

		goHome();
		draw();

	} );
	window.addEventListener( 'resize', () => {

		resize();
		draw();

	} );

	await apply();
	draw();
	state.ready = true;

}

function fail( error ) {

	console.error( error );
	setStatus( `error: ${ error.message ?? error }`, true );

}

main().catch( fail );
